"""Row packing for OSQP and the verifier's separating-axis broad phase: exact, never optimistic."""

import fcl
import numpy as np
import pytest

from safety.box_distance import box_signed_distance, box_signed_distances
from safety.collision import _fcl_pairs, min_clearance, min_clearances, pair_clearance
from safety.row_packing import RowDuals, binding_rows, pack, row_capacity


def test_row_capacity_rounds_up_and_grows():
    assert row_capacity(0) == 8
    assert row_capacity(17) == 24 and row_capacity(129) == 144  # fine steps: little padding
    assert all(row_capacity(k) >= k and row_capacity(k) - k < max(8, k // 8) + 1 for k in range(1025))
    assert row_capacity(1024) == 1024
    assert row_capacity(1025) == 1280
    with pytest.raises(ValueError, match="do not fit"):
        pack(np.ones((3, 2)), np.zeros(3), np.ones(3), np.ones(3, bool), 2)


def test_dropped_rows_cannot_bind_anywhere_in_the_box():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(200, 4))
    c = rng.normal(size=4)
    lo = A @ c - rng.uniform(-1.0, 8.0, 200)
    lo[::7] = -np.inf  # slots without an obstacle
    keep = binding_rows(A, lo, c, 1.0)
    assert not keep[::7].any()
    z = c + rng.uniform(-1.0, 1.0, size=(5000, 4))  # points of the trust-region box
    drop = ~keep & np.isfinite(lo)
    assert (A[drop] @ z.T >= lo[drop, None]).all()  # every dropped row holds on the whole box
    # a kept row is violated somewhere in the box (at its worst corner)
    worst = c[None] - np.sign(A[keep])  # the box corner minimising each kept row
    assert ((A[keep] * worst).sum(1) <= lo[keep] + 1e-9).all()


def test_packed_qp_has_the_full_qps_solution():
    import osqp
    import scipy.sparse as sp

    rng = np.random.default_rng(1)
    n, m = 6, 80
    A = rng.normal(size=(m, n))
    c = np.zeros(n)
    lo = A @ c + rng.uniform(-6.0, 0.5, m)
    r = 1.0
    target = rng.normal(size=n) * 3

    def solve(A_, lo_):
        A_all = sp.csc_matrix(np.vstack([A_, np.eye(n)]))
        s = osqp.OSQP()
        s.setup(sp.csc_matrix(2 * np.eye(n)), -2 * target, A_all, np.concatenate([lo_, c - r]),
                np.concatenate([np.full(len(lo_), np.inf), c + r]), eps_abs=1e-8, eps_rel=1e-8, max_iter=20000,
                polishing=True, verbose=False)
        return s.solve(raise_error=False).x

    keep = binding_rows(A, lo, c, r)
    assert keep.sum() < m  # something was dropped
    A_p, lo_p, _ = pack(A, lo, np.ones(m), keep, row_capacity(int(keep.sum())))
    assert np.allclose(solve(A, lo), solve(A_p, lo_p), atol=1e-5)


def test_row_duals_follow_their_layout_rows_into_another_packing():
    from safety.osqp_structure import TrustRegionQP

    rng = np.random.default_rng(6)
    n, L = 4, 60
    H = np.eye(n)
    A = rng.normal(size=(L, n))
    lo = A @ np.zeros(n) + rng.uniform(-3.0, 1.0, L)  # some rows violated at the centre: slacks in use
    price = np.full(L, 1e3)
    raw = rng.normal(size=n)

    def solve(keep, duals=None):
        cap = row_capacity(int(keep.sum()))
        qp = TrustRegionQP(H, cap, soft=True, eps=1e-5, max_iter=20000)
        A_p, lo_p, price_p = pack(A, lo, price, keep, cap)
        y0 = None if duals is None else duals.pack(keep, qp.m, qp.ns)
        res = qp.solve(raw, A_p, lo_p, np.zeros(n), 2.0, price_p, duals=y0)
        return res, RowDuals.unpack(res.y, keep, qp.m)

    first = binding_rows(A, lo, np.zeros(n), 2.0)
    res1, duals = solve(first)
    assert (duals.rows[~first] == 0).all() and (np.abs(duals.rows[first]) > 1.0).any()
    # another packing of the same layout rows (some dropped, so they move up): each keeps its multiplier
    second = first.copy()
    second[np.nonzero(first)[0][:5]] = False
    cap = row_capacity(int(second.sum()))
    y0 = duals.pack(second, cap + n, cap)
    k = int(second.sum())
    assert np.array_equal(y0[:k], duals.rows[second]) and np.array_equal(y0[cap + n:cap + n + k], duals.slacks[second])
    assert not y0[k:cap + n].any() and not y0[cap + n + k:].any()  # padding and trust region start at zero
    # warm-started from its own solution's duals, the same problem converges at once to the same point
    again, _ = solve(first, duals)
    cold, _ = solve(first)
    assert again.info.iter < cold.info.iter
    assert np.allclose(again.x[:n], res1.x[:n], atol=1e-4)


def test_kinematic_rows_that_hold_at_the_centre_stay_hard_in_the_soft_problem():
    from safety.linearize import Layout
    from safety.osqp_structure import TrustRegionQP
    from safety.slack_prices import pinned_slacks

    layout = Layout(horizon=2, substeps=1, agent_slots=1, boundary_slots=0, divider_slots=0)
    L, k, n = layout.linear_rows, layout.safety_rows, 4
    rng = np.random.default_rng(7)
    A = rng.normal(size=(L, n))
    centre = np.zeros(n)
    lo = np.full(L, -np.inf)
    lo[:k] = 0.5  # safety rows, all violated at the centre (A @ 0 = 0 < 0.5)
    lo[k:k + 4] = -0.2  # kinematic rows that hold at the centre
    lo[k + 4:k + 6] = 0.3  # kinematic rows broken there
    pinned = pinned_slacks(layout, A, lo, centre)
    assert pinned.tolist() == [False] * (k) + [True] * 4 + [False] * (L - k - 4)
    # pull the plan hard through the pinned rows: without pins their slacks pay, with pins they hold
    raw = -10.0 * (A[k:k + 4].sum(0))
    qp = TrustRegionQP(np.eye(n), L, soft=True, eps=1e-6, max_iter=20000)
    price = np.full(L, 1.0)
    free = qp.solve(raw, np.where(np.isfinite(lo)[:, None], A, 0.0), lo, centre, 5.0, price)
    held = qp.solve(raw, np.where(np.isfinite(lo)[:, None], A, 0.0), lo, centre, 5.0, price, pinned=pinned)
    z_free, z_held = free.x[:n], held.x[:n]
    assert (A[k:k + 4] @ z_free < lo[k:k + 4] - 1e-3).any()  # cheap slacks: the limit is broken
    assert (A[k:k + 4] @ z_held >= lo[k:k + 4] - 1e-4).all()  # pinned: it holds
    assert np.abs(held.x[n:][pinned]).max() <= 1e-4 and (held.x[n:][~pinned] >= -1e-6).all()


def _random_pairs(rng, P: int, A: int):
    """Ego poses (P, 2), (P,) and agent boxes (A, P, 2), (A, P), sizes (A, 2), scattered over 16 m."""
    return (rng.uniform(-8, 8, (P, 2)), rng.uniform(-np.pi, np.pi, P), rng.uniform(-8, 8, (A, P, 2)),
            rng.uniform(-np.pi, np.pi, (A, P)), rng.uniform(0.5, 6.0, (A, 2)))


def test_compiled_box_distance_is_fcls():
    rng = np.random.default_rng(2)
    P, A = 30, 12
    ec, ey, ac, ay, sz = _random_pairs(rng, P, A)
    ref = np.zeros((A, P))  # fcl on every pair
    _fcl_pairs([(a, p) for a in range(A) for p in range(P)], ec, ey, (4.084, 1.85), ac, ay, sz, ref)
    assert (ref < 0).mean() > 0.05 and (ref > 0).mean() > 0.5  # both overlaps and gaps are exercised
    exact = box_signed_distance(ec, ey, (4.084, 1.85), ac, ay, sz)
    assert np.allclose(exact, ref, atol=1e-9)
    values = pair_clearance(ec, ey, (4.084, 1.85), ac, ay, sz, threshold=0.0)
    assert np.allclose(values[ref < 0.0], ref[ref < 0.0], atol=1e-9)
    _, smallest = min_clearance(ec, ey, (4.084, 1.85), ac, ay, sz, bound=-np.inf)
    assert smallest == pytest.approx(ref.min(), abs=1e-9)  # made exact although nothing was below the bound


def test_fcl_confirms_only_within_a_band_far_wider_than_its_disagreement():
    # the verifier lets fcl recompute only pairs within CONFIRM_BAND of a decision: the compiled distance
    # must agree with fcl far inside that band in the hard cases too (aligned and perpendicular boxes, one box
    # inside the other, edges touching)
    from safety.collision import CONFIRM_BAND

    rng = np.random.default_rng(3)
    worst = 0.0
    for case in range(8):
        P, A = 25, 20
        ec = rng.uniform(-3, 3, (P, 2))
        ey = rng.uniform(-np.pi, np.pi, P)
        ac = ec[None] + rng.normal(0.0, (0.3, 1.5, 4.0)[case % 3], (A, P, 2))
        ay = {0: np.broadcast_to(ey, (A, P)), 1: np.broadcast_to(ey + np.pi / 2, (A, P))}.get(
            case % 4, rng.uniform(-np.pi, np.pi, (A, P)))
        sz = np.stack([rng.uniform(0.2, 12.0, A), rng.uniform(0.2, 4.0, A)], 1)
        if case == 7:  # edge to edge: aligned boxes exactly side by side
            ay = np.broadcast_to(ey, (A, P))
            side = (1.85 + sz[:, 1:2]) / 2
            ac = ec[None] + side[..., None] * np.stack([-np.sin(ey), np.cos(ey)], -1)[None]
        ref = np.zeros((A, P))
        _fcl_pairs([(a, p) for a in range(A) for p in range(P)], ec, ey, (4.084, 1.85), ac, ay, sz, ref)
        exact = box_signed_distance(ec, ey, (4.084, 1.85), ac, np.ascontiguousarray(ay), sz)
        worst = max(worst, float(np.abs(exact - ref).max()))
        if case == 0:
            assert (ref < -1.0).any()  # deep overlaps, some boxes inside others
    assert worst <= 1e-3 * CONFIRM_BAND


def test_clearances_for_several_ego_sizes_are_each_sizes_own():
    """One compiled pass for the real and the inflated footprint gives each size's own numbers, bit for
    bit, the fcl confirmations (near each bound, and the minimum) included."""
    rng = np.random.default_rng(4)
    P, A = 24, 10
    ec, ey, ac, ay, sz = _random_pairs(rng, P, A)
    sizes = ((4.084, 1.85), (10.084, 4.85))
    one = [box_signed_distance(ec, ey, s, ac, ay, sz) for s in sizes]
    both = box_signed_distances(ec, ey, sizes, ac, ay, sz)
    assert both.shape == (2, A, P) and all(b.tobytes() == o.tobytes() for b, o in zip(both, one, strict=True))
    bounds = (one[0][3, 5], np.where(rng.random((A, P)) < 0.5, one[1], 0.3))  # some pairs exactly at their bound
    for below in ((np.inf, np.inf), (-np.inf, 1e-6)):
        got = min_clearances(ec, ey, sizes, ac, ay, sz, bounds, below)
        for (v, m), s, b, lim in zip(got, sizes, bounds, below, strict=True):
            v1, m1 = min_clearance(ec, ey, s, ac, ay, sz, b, lim)
            assert v.tobytes() == v1.tobytes() and m == m1


def test_fcl_distance_first_where_the_compiled_value_says_apart_is_the_same_number():
    from safety.collision import Z_EXTENT, _place, _signed_distance

    rng = np.random.default_rng(5)
    ego, ag = (fcl.CollisionObject(fcl.Box(4.084, 1.85, Z_EXTENT)), fcl.CollisionObject(fcl.Box(4.5, 2.0, Z_EXTENT)))
    kinds = set()
    for _ in range(400):
        ec, ey = rng.uniform(-3, 3, (1, 2)), rng.uniform(-np.pi, np.pi, 1)
        ac, ay = rng.uniform(-6, 6, (1, 1, 2)), rng.uniform(-np.pi, np.pi, (1, 1))
        hint = float(box_signed_distance(ec, ey, (4.084, 1.85), ac, ay, np.array([[4.5, 2.0]]))[0, 0])
        _place(ego, ey[0], *ec[0])
        _place(ag, ay[0, 0], *ac[0, 0])
        for h in (hint, -hint, 0.0, 5.0):  # the true hint, and wrong ones: fcl still decides
            assert _signed_distance(ego, ag, h) == _signed_distance(ego, ag)
        kinds.add(hint > 0)
    assert kinds == {True, False}
