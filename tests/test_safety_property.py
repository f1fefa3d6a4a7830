"""Property test over random scenes, per backend: no exception; `solved` passes the verifier; safe plans
come back unchanged; QP and NLP agree on small feasible cases.

1,000 scenes for each backend in the default run (the issue's count; the NLP's take ~20 s on this machine).
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from safety import FilterConfig, FilterStatus, SafetyFilter
from safety.check import verify
from safety.objective import cost_matrix
from safety.random_scene import random_scene

EXAMPLES = {"qp": 1000, "nlp": 1000}
FILTERS = {b: SafetyFilter(FilterConfig(backend=b)) for b in ("qp", "nlp")}
H = cost_matrix(6, FilterConfig())

scenes = st.tuples(st.integers(0, 2**32 - 1), st.integers(0, 3), st.integers(0, 4))


def check_result(f: SafetyFilter, seed: int, n_agents: int, n_map: int):
    inp = random_scene(np.random.default_rng(seed), n_agents, n_map)
    r = f.filter(inp)  # must not raise
    assert r.status in set(FilterStatus)
    assert r.trajectory.shape == (6, 4) and np.isfinite(r.trajectory).all()
    raw_v = verify(inp, inp.plan, f.config)
    if raw_v.ok:
        assert r.status == FilterStatus.UNCHANGED and np.array_equal(r.trajectory[:, :2], inp.plan)
    else:
        assert r.status != FilterStatus.UNCHANGED
        if not r.intervened:  # the raw plan itself was the minimum-violation plan
            assert r.status == FilterStatus.RELAXED and np.array_equal(r.trajectory[:, :2], inp.plan)
    v = verify(inp, r.trajectory[:, :2], f.config)
    if r.status == FilterStatus.SOLVED:
        assert v.ok and v.kinematics_ok, v.failures
    for k in ("agent", "boundary", "direction", "collision"):  # honest margins
        a, b = getattr(r.margins, k), getattr(v.margins, k)
        assert (math.isinf(a) and math.isinf(b)) or abs(a - b) < 1e-9
    return inp, r


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["qp", "nlp"])
def test_random_scenes(backend):
    @settings(max_examples=EXAMPLES[backend], deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(scenes)
    def run(args):
        check_result(FILTERS[backend], *args)

    run()


@pytest.mark.slow
@settings(max_examples=60, deadline=None, database=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(scenes)
def test_qp_and_nlp_agree_on_small_feasible_cases(args):
    inp, rq = check_result(FILTERS["qp"], *args)
    _, rn = check_result(FILTERS["nlp"], *args)
    if rq.status == rn.status == FilterStatus.SOLVED:
        eq = (rq.trajectory[:, :2] - inp.plan).reshape(-1)
        en = (rn.trajectory[:, :2] - inp.plan).reshape(-1)
        cq, cn = eq @ H @ eq, en @ H @ en
        if cq < 2.0:  # small interventions: the same local optimum
            assert abs(cq - cn) <= 0.3 * max(cq, cn) + 0.05, (cq, cn)
    if rq.status == FilterStatus.UNCHANGED:
        assert rn.status == FilterStatus.UNCHANGED
