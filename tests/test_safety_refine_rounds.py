"""The QP's refinement rounds (safety.qp_backend, off by default): after `sqp_iterations`, a feasible round
that still moved gets up to `sqp_refine_rounds` more hard rounds, which only refine it."""

import numpy as np

from safety import FilterConfig, FilterStatus, SafetyFilter
from safety.random_scene import random_scene


def _scene():
    rng = np.random.default_rng(123)  # 4 agents, half of them near the plan, 10 map elements: the first scene
    return random_scene(rng, 4, 10, token="s2_a4_0", near_fraction=0.5)


def test_refinement_rounds_turn_a_fallback_into_a_solved_plan():
    """Without them the fourth round's plan (which still moved) fails the verifier and so do the earlier
    ones: braking comes back; two more rounds around it find a plan that passes."""
    without = SafetyFilter(FilterConfig()).filter(_scene())
    refined = SafetyFilter(FilterConfig(sqp_refine_rounds=2)).filter(_scene())
    assert without.status == FilterStatus.FALLBACK, without.message
    assert refined.status == FilterStatus.SOLVED, refined.message
    assert refined.iterations > FilterConfig().sqp_iterations


def test_no_refinement_where_the_rounds_settled():
    """A scene the four rounds settle (the plan moved less than 1 mm): the same result either way."""
    from safety.scenarios import stopped_vehicle

    a = SafetyFilter(FilterConfig()).filter(stopped_vehicle())
    b = SafetyFilter(FilterConfig(sqp_refine_rounds=2)).filter(stopped_vehicle())
    assert a.status == b.status == FilterStatus.SOLVED
    assert np.array_equal(a.trajectory, b.trajectory) and a.iterations == b.iterations
