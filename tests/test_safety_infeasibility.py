"""The hard round's infeasibility certificate (safety.infeasibility): a proof where it says so, and OSQP agrees."""

import numpy as np
import osqp
import pytest
import scipy.sparse as sp

from safety.infeasibility import certainly_infeasible

ACCEPTED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


def _osqp_status(A, lo, c, r, eps):
    """OSQP's outcome on min |x|^2 s.t. A x >= lo, |x - c|_inf <= r (r may be infinite)."""
    n = A.shape[1]
    s = osqp.OSQP()
    inf = osqp.constant("OSQP_INFTY")
    s.setup(sp.identity(n, format="csc"), np.zeros(n), sp.csc_matrix(np.vstack([A, np.eye(n)])),
            np.concatenate([np.maximum(lo, -inf), np.maximum(c - r, -inf)]),
            np.concatenate([np.full(len(lo), inf), np.minimum(c + r, inf)]),
            eps_abs=eps, eps_rel=eps, max_iter=4000, verbose=False)
    return s.solve(raise_error=False).info.status_val


def test_certainly_infeasible_only_where_no_point_of_the_box_is_acceptable():
    rng = np.random.default_rng(4)
    c, r, eps = np.zeros(4), 1.0, 1e-4
    A = np.vstack([rng.normal(size=(20, 4)), [[1.0, 0.0, 0.0, 0.0]]])
    lo = A @ c - rng.uniform(1.0, 3.0, 21)  # every row holds at the centre
    assert not certainly_infeasible(A, lo, c, r, eps)
    lo[-1] = r + 0.005  # x_0 >= 1.005: out of the box by 5 mm, within what OSQP's tolerances may accept
    assert not certainly_infeasible(A, lo, c, r, eps)
    lo[-1] = r + 0.5  # out of the box by 0.5 m: no acceptable point
    assert certainly_infeasible(A, lo, c, r, eps)
    # without a trust region only x_0 gets a bound, and no row bounds the others: nothing is certain
    assert not certainly_infeasible(A, lo, c, np.inf, eps)
    assert _osqp_status(A, lo, c, r, eps) not in ACCEPTED  # and OSQP finds no solution either


def _chain(T: int = 6, v_dt: float = 2.0, need_last: float = 30.0):
    """Arc lengths s_1..s_T from s_0 = 0: no reversing, at most v_dt a step, s_T >= need_last (an agent
    closing in from behind that must be outrun): no trust region bounds anything, the chain does."""
    rows, lo = [], []
    for t in range(T):
        no_back = np.zeros(T)
        no_back[t] = 1.0
        speed = np.zeros(T)
        speed[t] = -1.0
        if t:
            no_back[t - 1] = -1.0
            speed[t - 1] = 1.0
        rows += [no_back, speed]
        lo += [0.0, -v_dt]
    last = np.zeros(T)
    last[-1] = 1.0
    return np.array(rows + [last]), np.array(lo + [need_last])


@pytest.mark.parametrize("need_last, certain", [(30.0, True), (13.5, True), (12.0 + 1e-3, False), (11.0, False)])
def test_a_chain_of_rows_proves_infeasibility_without_a_trust_region(need_last, certain):
    # the chain reaches at most 6 x 2 = 12 m; the loosening (OSQP's tolerance) adds up along it (~0.5 m here)
    A, lo = _chain(need_last=need_last)
    c, eps = np.zeros(6), 1e-4
    assert certainly_infeasible(A, lo, c, np.inf, eps) is certain
    if certain:
        assert _osqp_status(A, lo, c, np.inf, eps) not in ACCEPTED
    A_pad = np.vstack([A, np.zeros((5, 6))])  # unused slots (bound -inf, as packed) change nothing
    lo_pad = np.concatenate([lo, np.full(5, -np.inf)])
    assert certainly_infeasible(A_pad, lo_pad, c, np.inf, eps) is certain


def test_never_certain_where_a_point_satisfies_every_row():
    rng = np.random.default_rng(11)
    for case in range(300):
        n = int(rng.choice([6, 12]))
        m = int(rng.integers(4, 60))
        A = rng.normal(size=(m, n)) * (rng.random((m, n)) < rng.uniform(0.15, 0.6))  # sparse rows, as linearised
        x = rng.normal(0.0, 10.0, n)
        lo = A @ x - rng.exponential(0.5, m) * (rng.random(m) < 0.7)  # 30% of the rows hold with equality at x
        lo[rng.random(m) < 0.2] = -np.inf  # unused slots
        r = np.inf if case % 2 else float(rng.uniform(0.1, 3.0))
        c = x + (0.0 if not np.isfinite(r) else rng.uniform(-r, r, n))  # x inside the box
        assert not certainly_infeasible(A, lo, c, r, 1e-4), case


def test_no_claim_from_empty_or_non_finite_rows():
    c = np.zeros(3)
    assert not certainly_infeasible(np.zeros((0, 3)), np.zeros(0), c, np.inf, 1e-4)  # no rows
    A = np.array([[1.0, 0.0, 0.0], [np.nan, 1.0, 0.0]])
    assert not certainly_infeasible(A, np.array([-np.inf, 5.0]), c, 1.0, 1e-4)  # a NaN row proves nothing
    assert not certainly_infeasible(A[:1], np.array([np.nan]), c, 1.0, 1e-4)  # nor a NaN bound
    assert certainly_infeasible(A[:1], np.array([5.0]), c, 1.0, 1e-4)  # x_0 >= 5 in |x| <= 1: a proof
