"""How the filter chooses when nothing passes (safety.filter): a nearly drivable plan that does not collide
beats a drivable one whose real footprint collides; drivability ranks first otherwise."""

import math

import numpy as np
import pytest

from safety import FilterConfig, FilterStatus, SafetyFilter
from safety.backend import SolveOutput
from safety.kinematics import kinematic_excess, kinematic_violations
from safety.scenarios import DT, T, scene, straight_plan

TIMES = DT * np.arange(1, T + 1)
# a lane change of 3.5 m to the left at 8 m/s over 3 s (lateral accel <= 1.9 m/s^2)
SWERVE = np.stack([8.0 * TIMES, 3.5 * (1 - np.cos(np.pi * TIMES / 3.0)) / 2], 1)


class Swerve:
    """A backend whose only candidate is the lane change."""

    name = "swerve"

    def solve(self, prep, cfg):
        return SolveOutput(SWERVE, 1, 0.0, True)


def _stopped_car_and_follower(accel: float):
    """A car stopped 20 m ahead in the ego's lane (the raw plan, 8 m/s on, drives into it) and a car 10 m
    behind at 8 m/s (it runs into the braking ego). `accel`: the ego's, which only the first step's jerk
    sees: 5.1 m/s^2 puts every plan that holds its speed 1.5% over the jerk limit, 7.0 m/s^2 40% over."""
    stopped = ([20.0, 0.0, 4.5, 1.9, 0.0], None)
    follower = ([-10.0, 0.0, 4.5, 1.9, 0.0], np.stack([-10.0 + 8.0 * TIMES, np.zeros(T)], 1))
    return scene(straight_plan(8.0), 8.0, [stopped, follower], (), "follower", accel=accel)


def test_kinematic_excess_is_the_largest_excess_as_a_fraction_of_its_limit():
    cfg = FilterConfig()
    assert kinematic_excess(straight_plan(8.0), DT, 8.0, 0.0, cfg, cfg.tolerance) == 0.0
    # holding 8 m/s from 5.1 m/s^2: a jerk of -10.2 m/s^3 against 10
    assert kinematic_excess(straight_plan(8.0), DT, 8.0, 5.1, cfg, cfg.tolerance) == pytest.approx(0.02)
    back = -straight_plan(2.0)
    assert kinematic_excess(back, DT, 0.0, 0.0, cfg, cfg.tolerance) == math.inf  # reversing


@pytest.mark.parametrize(("accel", "allowed", "status"), [
    (5.1, 0.1, FilterStatus.RELAXED),  # the lane change is 1.5% over: it wins over braking into the follower
    (5.1, 0.0, FilterStatus.FALLBACK),  # no excess allowed: drivability first, braking (which collides)
    (7.0, 0.1, FilterStatus.FALLBACK),  # the lane change is 40% over: braking
])
def test_a_nearly_drivable_plan_that_does_not_collide_beats_braking_that_does(accel, allowed, status):
    inp = _stopped_car_and_follower(accel)
    cfg = FilterConfig(collision_over_kinematics=allowed)
    r = SafetyFilter(cfg, backend=Swerve()).filter(inp)
    assert r.raw_margins.collision < -1.0  # the raw plan drives into the stopped car
    assert r.status == status, r.message
    if status == FilterStatus.RELAXED:
        assert np.allclose(r.trajectory[:, :2], SWERVE)
        assert r.margins.collision > 0.5 and not r.kinematics_ok
        assert r.message.startswith("the minimum-violation plan collides") and "jerk" in r.message
    else:
        assert r.margins.collision < -1.0 and r.kinematics_ok  # braking: drivable, run into from behind


def test_the_knob_is_validated():
    with pytest.raises(ValueError, match="collision_over_kinematics"):
        FilterConfig(collision_over_kinematics=-0.1)


@pytest.mark.parametrize(("shift", "wins"), [(0.66, True), (0.75, False)])
def test_a_drivable_raw_plan_that_collides_loses_to_a_nearly_drivable_candidate(shift, wins):
    """The ego holds 8 m/s from accel 0, so the raw plan is drivable (and drives into the stopped car): a
    candidate that breaks a kinematic limit is then verified in full only where it is nearly drivable. The
    lane change started `shift` m further on jerks 2.5% over the limit (0.66 m: it wins) or 17% (0.75 m:
    the raw plan comes back as it is, since braking into the follower violates more)."""
    candidate = SWERVE + np.array([shift, 0.0])

    class Shifted:
        name = "shifted"

        def solve(self, prep, cfg):
            return SolveOutput(candidate, 1, 0.0, True)

    cfg = FilterConfig()
    inp = _stopped_car_and_follower(0.0)
    assert kinematic_violations(inp.plan, DT, 8.0, 0.0, cfg, cfg.tolerance) == []
    excess = kinematic_excess(candidate, DT, 8.0, 0.0, cfg, cfg.tolerance)
    assert (0.0 < excess <= cfg.collision_over_kinematics) == wins
    r = SafetyFilter(cfg, backend=Shifted()).filter(inp)
    assert r.status == FilterStatus.RELAXED and r.intervened == wins, r.message
    if wins:
        assert np.allclose(r.trajectory[:, :2], candidate) and r.margins.collision > 0.5
    else:
        assert np.array_equal(r.trajectory[:, :2], inp.plan) and r.margins.collision < -1.0
