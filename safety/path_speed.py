"""A second QP candidate: keep the raw path, re-time the plan along it (slow down, stop, or speed up).

Most real conflicts (a queue, a car cutting in, a pedestrian) are resolved by braking on the same path;
the full 2-D SQP can wander off in a crowded scene where that works. Variables: arc lengths s_t along the
raw path (origin first, extended straight beyond its end); positions z = path(s), linearised around the
iterate as z ~ z_k + G (s - s_k) with G the path tangents, so the very same rows (safety.linearize, the
QP's kinematic rows) apply: A_z G s >= l - A_z (z_k - G s_k). Objective: the arc-length deviation from
the raw timing, per step and smoothly. OSQP, one structure per layout, updated and warm-started.
"""

from __future__ import annotations

import time

import numpy as np

from safety.infeasibility import certainly_infeasible
from safety.linearize import Layout
from safety.objective import step_cost_matrix
from safety.osqp_structure import SOLVED, UNFINISHED, TrustRegionQP
from safety.prepare import Prepared
from safety.row_packing import binding_rows, pack, pack_flags, row_capacity
from safety.slack_prices import SOFT_ITER_FACTOR, pinned_slacks, slack_prices

EXTEND = 30.0  # [m] straight extension beyond the raw path's end
HARD_EPS = 1e-4  # OSQP tolerance of the hard re-timing problem
SOFT_RADIUS = 4.0  # [m] trust region of a minimum-violation re-timing round
# [m] trust region of every re-timing round after the first, hard or minimum-violation (2 m before:
# more plans ended in braking, docs/safety_filter_latency.md)
ROUND_RADIUS = 4.0


def _path(plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.vstack([np.zeros((1, 2)), plan])
    seg = np.diff(pts, axis=0)
    keep = np.linalg.norm(seg, axis=1) > 1e-6
    pts = np.vstack([pts[:1], pts[1:][keep]])
    if len(pts) < 2:  # no motion in the raw plan: the path is the t0 heading
        pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    d = pts[-1] - pts[-2]
    pts = np.vstack([pts, pts[-1] + EXTEND * d / np.linalg.norm(d)])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return pts, s


def _at(pts: np.ndarray, s_path: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.clip(s, 0.0, s_path[-1])
    z = np.stack([np.interp(s, s_path, pts[:, 0]), np.interp(s, s_path, pts[:, 1])], 1)
    i = np.clip(np.searchsorted(s_path, s, side="right") - 1, 0, len(pts) - 2)
    tan = pts[i + 1] - pts[i]
    return z, tan / np.linalg.norm(tan, axis=1, keepdims=True)


def path_problem(layout: Layout, cfg, soft: bool, rows: int) -> TrustRegionQP:
    """The OSQP structure of a re-timing round over the T arc lengths (`rows` packed rows), hard or soft."""
    max_iter = cfg.osqp_max_iter if not soft else int(SOFT_ITER_FACTOR * cfg.osqp_max_iter)
    return TrustRegionQP(step_cost_matrix(layout.horizon, cfg), rows, soft, HARD_EPS if not soft else 1e-3, max_iter)


def cached_path_problem(problems: dict, layout: Layout, cfg, soft: bool, rows: int) -> TrustRegionQP:
    """The re-timing structure of `rows` packed rows from `problems` (keyed (horizon, rows, soft)), built
    on first use."""
    key = (layout.horizon, rows, soft)
    if key not in problems:
        problems[key] = path_problem(layout, cfg, soft, rows)
    return problems[key]


def retime_along_path(prep: Prepared, cfg, layout: Layout, problems: dict, rows_fn, rounds: int = 3,
                      first_soft_radius: float = SOFT_RADIUS) -> tuple[list[np.ndarray], bool]:
    """Plans on the raw path, latest round first, and whether the first round's minimum-violation solve
    ended on its trust region `first_soft_radius` [m] (later ones: SOFT_RADIUS), where a wider one could do
    better (from speed, a stop is farther than SOFT_RADIUS along the path; a solve that ends inside it is
    the wider one's too: the problem is convex). `rows_fn(prep, plan, layout, cfg) -> (A_z, l)`: the rows
    linearised around `plan` (safety.qp_backend.round_rows; not written to here)."""
    raw = np.asarray(prep.inp.plan, np.float64)
    T = len(raw)
    pts, s_path = _path(raw)
    s_raw = np.interp(0, [0], [0]) + np.concatenate([np.cumsum(np.linalg.norm(np.diff(
        np.vstack([np.zeros((1, 2)), raw]), axis=0), axis=1))])
    s = s_raw.copy()
    out = []
    capped = False
    price = slack_prices(layout, cfg)
    for it in range(rounds):
        if it and time.perf_counter() >= prep.deadline:
            break  # the time budget is spent (cfg.time_budget_ms)
        z, tan = _at(pts, s_path, s)
        A_z, lo = rows_fn(prep, z, layout, cfg)
        G = np.zeros((2 * T, T))
        for t in range(T):
            G[2 * t:2 * t + 2, t] = tan[t]
        A_s = A_z @ G
        l_s = lo - A_z @ (z.reshape(-1) - G @ s)
        radius = np.inf if it == 0 else ROUND_RADIUS
        res = None
        for soft in (False, True):
            if soft and time.perf_counter() >= prep.deadline:
                break  # the time budget is spent: no minimum-violation solve
            rad = radius if not soft else min(radius, first_soft_radius if it == 0 else SOFT_RADIUS)
            if not soft and certainly_infeasible(A_s, l_s, s, rad, HARD_EPS):
                continue  # a row no re-timing within the trust region satisfies: straight to minimum violation
            keep = binding_rows(A_s, l_s, s, rad)  # only rows that can bind (same feasible set)
            cap = row_capacity(int(keep.sum()))
            A_p, l_p, price_p = pack(A_s, l_s, price, keep, cap)
            pinned = pack_flags(pinned_slacks(layout, A_s, l_s, s), keep, cap) if soft else None
            res = cached_path_problem(problems, layout, cfg, soft, cap).solve(s_raw, A_p, l_p, s, rad, price_p,
                                                                              prep.deadline, pinned=pinned)
            # a soft solve stopped at the iteration or time limit is still a candidate
            if res.info.status_val in SOLVED or (soft and res.info.status_val in UNFINISHED):
                break
            res = None
        if res is None or res.x is None or not np.all(np.isfinite(res.x[:T])):
            break
        capped = capped or (it == 0 and soft and float(np.abs(res.x[:T] - s).max()) >= rad - 1e-3)
        new = np.maximum.accumulate(np.clip(res.x[:T], 0.0, None))  # never backwards along the path
        step = float(np.abs(new - s).max())
        s = new
        out.append(_at(pts, s_path, s)[0])
        if step < 1e-3:
            break
    return out[::-1], capped
