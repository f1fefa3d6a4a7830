"""`time_budget_ms`: the search ends early enough that the verifications after it fit, the backends start no
new round after that, OSQP and IPOPT stop, and the wrapper still verifies what it returns. Timing-free checks: a deadline already passed, or
none; the wall-time figures are the benchmark's (`vad bench filter --budgets`)."""

import math
import re
import time

import numpy as np
import pytest

from safety import FilterConfig, SafetyFilter
from safety.check import verify
from safety.nlp_backend import NLPBackend
from safety.osqp_structure import TrustRegionQP
from safety.prepare import prepare
from safety.qp_backend import QPBackend
from safety.random_scene import random_scene
from safety.result import FilterStatus
from safety.time_budget import TimeBudget


def _scene(index: int = 4):
    """Scene a8_4 of the docs' A/B scenes: the QP needs its 4 rounds, IPOPT ~24 iterations."""
    rng = np.random.default_rng(7 + 1000 * 8 + 20)
    for i in range(index + 1):
        inp = random_scene(rng, 8, 20, token=f"a8_{i}", near_fraction=0.15)
    return inp


@pytest.mark.parametrize("bad", [-1.0, math.nan])
def test_a_negative_or_nan_budget_is_refused(bad):
    with pytest.raises(ValueError, match="time_budget_ms"):
        FilterConfig(time_budget_ms=bad)


def test_no_round_starts_after_the_deadline():
    cfg = FilterConfig()
    inp = _scene()
    free = QPBackend(cfg).solve(prepare(inp, cfg), cfg)
    assert free.converged and free.iterations == 4
    spent = QPBackend(cfg).solve(prepare(inp, cfg, deadline=time.perf_counter()), cfg)
    assert not spent.converged and spent.iterations == 0 and spent.message == "no solver round finished"
    # a deadline far ahead changes nothing, bit for bit
    later = QPBackend(cfg).solve(prepare(inp, cfg, deadline=time.perf_counter() + 1e6), cfg)
    assert later.iterations == free.iterations and later.plan.tobytes() == free.plan.tobytes()


def test_osqp_stops_at_the_deadline_and_the_next_solve_has_no_limit():
    H = np.eye(2)
    qp = TrustRegionQP(H, 1, soft=False, eps=1e-6, max_iter=1000)
    A, lo, raw = np.array([[1.0, 1.0]]), np.array([1.0]), np.zeros(2)
    res = qp.solve(raw, A, lo, deadline=time.perf_counter() - 1.0)
    assert res.info.status_val == 8  # OSQP_TIME_LIMIT_REACHED
    res = qp.solve(raw, A, lo)
    assert res.info.status_val == 1 and np.allclose(res.x, [0.5, 0.5], atol=1e-4)


def test_a_spent_budget_ends_in_a_verified_result_that_says_so():
    cfg = FilterConfig(time_budget_ms=1e-6)  # spent before the backend starts
    inp = _scene()
    r = SafetyFilter(cfg).filter(inp)
    assert r.status in (FilterStatus.FALLBACK, FilterStatus.RELAXED)
    assert "time budget (1e-06 ms) ran out" in r.message
    assert r.margins == verify(inp, r.trajectory[:, :2], cfg).margins  # honest margins
    free = SafetyFilter(FilterConfig()).filter(inp)
    assert free.status == FilterStatus.SOLVED and "time budget" not in free.message


def test_ipopt_is_stopped_by_the_deadline_callback():
    cfg = FilterConfig(backend="nlp", time_budget_ms=1e6)
    inp = _scene()
    backend = NLPBackend(cfg)
    out = backend.solve(prepare(inp, cfg, deadline=time.perf_counter() + 1e6), cfg)
    plain = NLPBackend(FilterConfig(backend="nlp")).solve(prepare(inp, cfg), cfg)
    # the callback alone changes nothing: the same iterations and plan as without a budget
    assert out.converged and out.iterations == plain.iterations and np.array_equal(out.plan, plain.plan)
    nlp = next(iter(backend._problems.values()))
    assert nlp.deadline is not None
    nlp.deadline.deadline = time.perf_counter() - 1.0  # already passed: IPOPT stops at its first iteration
    n_x, n_g = nlp.solver.size1_in("x0"), nlp.solver.size1_in("lbg")
    nlp.solver(x0=np.ones(n_x), p=np.ones(nlp.solver.size1_in("p")), lbg=-np.inf * np.ones(n_g), ubg=np.inf)
    stats = nlp.solver.stats()
    assert stats["return_status"] == "User_Requested_Stop" and not stats["success"]
    # and the backend skips IPOPT where the QP used up the budget: the QP's own result stays
    spent = backend.solve(prepare(inp, cfg, deadline=time.perf_counter()), cfg)
    assert not spent.converged and spent.iterations == 0


def test_the_warm_up_builds_every_nlp_structure_a_budgeted_plan_can_need():
    """Under a budget no IPOPT structure (0.1-1 s, not interruptible) is built inside a plan's time."""
    cfg = FilterConfig(backend="nlp", time_budget_ms=1e6)
    f = SafetyFilter(cfg)
    f.warm_up()
    built = set(f.backend._problems)
    assert len(built) == 8  # 1, 2, 3, 4, 6, 8, 12, 16 row slots per pose at the default capacities
    rng = np.random.default_rng(3)
    for agents in (4, 16, 32, 64):
        f.filter(random_scene(rng, agents, 20, near_fraction=0.5))
    assert set(f.backend._problems) == built


def test_the_search_ends_early_enough_for_the_verifications_after_it():
    """The budget bounds the whole call: the search stops two verifications (one candidate, braking) early,
    each estimated by the last one measured; without a budget nothing is limited."""
    b = TimeBudget.start(100.0, 20.0, 0.003)
    assert b.limited and b.end == pytest.approx(100.02) and b.search_end() == pytest.approx(100.014)
    free = TimeBudget.start(100.0, 0.0, 0.003)
    assert not free.limited and free.search_end() == math.inf and free.fits()
    now = time.perf_counter()
    b = TimeBudget(end=now + 0.5, verify_s=0.2)
    assert b.fits() and b.fits(braking_pending=False)  # 0.4 s and 0.2 s fit in 0.5 s
    b.measured(0.3)
    assert not b.fits() and b.fits(braking_pending=False)  # 0.6 s does not, 0.3 s does


def test_candidates_that_no_longer_fit_are_dropped_and_the_message_says_so(monkeypatch):
    """A candidate is returned only verified: the search's first one always is (the reserve was made for
    it), a later one whose verification no longer fits is left out, and the message counts those."""
    rng = np.random.default_rng(32020)
    inp = [random_scene(rng, 32, 20, token=f"a{i}", near_fraction=0.15) for i in range(2)][1]  # no safe plan
    cfg = FilterConfig(time_budget_ms=1e6)
    out = QPBackend(cfg).solve(prepare(inp, cfg), cfg)
    assert out.converged and len(out.earlier) >= 2
    free = SafetyFilter(cfg).filter(inp)
    assert free.status == FilterStatus.RELAXED and "left unverified" not in free.message
    monkeypatch.setattr(TimeBudget, "fits", lambda self, braking_pending=True: False)
    r = SafetyFilter(cfg).filter(inp)
    assert r.status in (FilterStatus.FALLBACK, FilterStatus.RELAXED)
    left = int(re.search(r"the time budget \(1e\+06 ms\) left (\d+) candidates? unverified", r.message).group(1))
    assert 1 <= left <= len(out.earlier)  # every later one that is drivable
    if r.status == FilterStatus.RELAXED:  # then the one candidate verified (one of the search's) or the raw plan
        raw = np.asarray(inp.plan, np.float64)
        assert any(np.array_equal(r.trajectory[:, :2], p) for p in (raw, out.plan, *out.earlier))
        assert r.intervened == (not np.array_equal(r.trajectory[:, :2], raw))
    assert r.margins == verify(inp, r.trajectory[:, :2], cfg).margins


def test_a_budget_too_small_for_the_search_skips_it():
    cfg = FilterConfig(time_budget_ms=1e-6)
    r = SafetyFilter(cfg).filter(_scene())
    assert r.iterations == 0 and "ran out before the search" in r.message


def test_the_warm_up_under_a_budget_leaves_nothing_to_load_or_build_inside_a_plan(monkeypatch):
    """Under a budget the warm-up filters without it (every compiled kernel loads) and builds every OSQP
    structure; varied scenes afterwards load no compiled code and build no structure inside their time."""
    import numba.core.dispatcher as dispatcher

    cfg = FilterConfig(time_budget_ms=1e6)
    f = SafetyFilter(cfg)
    f.warm_up()
    built = (set(f.backend._problems), set(f.backend._path_problems))
    loaded = []
    orig = dispatcher.Dispatcher._compile_for_args

    def spy(self, *args, **kwargs):
        loaded.append(self.py_func.__name__)
        return orig(self, *args, **kwargs)

    monkeypatch.setattr(dispatcher.Dispatcher, "_compile_for_args", spy)
    rng = np.random.default_rng(11)
    for agents in (0, 3, 8, 32, 64):
        for n_map in (0, 5, 20, 100):  # more boundaries than slots and fewer (the slice of the nearest)
            f.filter(random_scene(rng, agents, n_map, near_fraction=0.3))
    assert loaded == []
    assert (set(f.backend._problems), set(f.backend._path_problems)) == built


def test_ipopt_stops_before_an_iteration_would_cross_the_deadline():
    """The callback estimates the next iteration by the last one: 0.6 s since the last call, with 1 s to
    the deadline from the first, stops; the first call of a solve stops only past the deadline."""
    from safety.nlp_backend import _Deadline

    cb = _Deadline(2, 1, 1)
    cb.deadline = time.perf_counter() + 1.0
    assert cb.eval([]) == [0]
    time.sleep(0.6)
    assert cb.eval([]) == [1]
    cb.deadline = time.perf_counter() + 1.0  # a new solve: no estimate yet
    assert cb.eval([]) == [0]
