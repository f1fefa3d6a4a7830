"""The constraint rows of one solver round, built around the current iterate (the raw plan first).

Separation rows (agents and boundaries) share one form, with the ego pose at sub-step alpha of interval t:
    g = a . (pos + r u) - h_E(a, u) - o >= 0,   pos = (1 - alpha) p_{t-1} + alpha p_t,   u = heading of pose t
a: unit separating direction (from the obstacle towards the ego), o: the obstacle's support plus the
required clearance (threshold or t0 barrier bound, plus the solver buffer), h_E: the ego box half-extent
along a (inflated box for the agent rule, the real box for the real-footprint and boundary rows).
The QP freezes u at the iterate (linear in p); the NLP keeps u = f(p). Direction rows require the segment
p_t - p_{t-1} to lie in the cone of half-angle alpha_max around the divider direction d (linear, exact).
Row slots are fixed (capacity x T x S), so the solvers keep one structure and only update numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from safety.check import barrier_bound
from safety.kinematic_rows import ROWS_PER_STEP
from safety.linearize_kernels import (
    agent_choice,
    agent_separation,
    agent_slots,
    boundary_slots,
    divider_slots,
    nearest_per_polyline,
    solver_poses,
)
from safety.poses import STATIONARY
from safety.prepare import Prepared


@dataclass(frozen=True)
class Layout:
    """Fixed sizes of one problem structure."""

    horizon: int  # T
    substeps: int  # S
    agent_slots: int
    boundary_slots: int
    divider_slots: int

    @property
    def poses(self) -> int:
        """Solver poses per interval: fractions 0, 1/S, ..., 1 (0 = the interval's start with its heading)."""
        return self.substeps + 1

    @property
    def sep_rows(self) -> int:
        return (self.agent_slots + self.boundary_slots) * self.horizon * self.poses

    @property
    def dir_rows(self) -> int:
        return self.divider_slots * self.horizon

    @property
    def safety_rows(self) -> int:
        """Separation rows and the direction cones (two rows per divider slot)."""
        return self.sep_rows + 2 * self.dir_rows

    @property
    def linear_rows(self) -> int:
        """Every linearised row of a round: the safety rows, then the kinematic rows."""
        return self.safety_rows + ROWS_PER_STEP * self.horizon

    def row_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """(sep_rows,) step index t (0-based pose t+1) and sub-step fraction alpha of each separation row
        (read-only arrays, built once per layout)."""
        return _row_steps(self)


@lru_cache(maxsize=64)
def _row_steps(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    T, S = layout.horizon, layout.poses
    t = np.repeat(np.arange(T), S)
    alpha = np.tile(fractions(layout.substeps), T)
    slots = layout.agent_slots + layout.boundary_slots
    out = np.tile(t, slots), np.tile(alpha, slots)
    for a in out:
        a.flags.writeable = False
    return out


@dataclass(frozen=True)
class Rows:
    sep_a: np.ndarray  # (R, 2) unit direction
    sep_o: np.ndarray  # (R,) [m] offset
    sep_hl: np.ndarray  # (R,) [m] ego half-length of the box this row uses
    sep_hw: np.ndarray  # (R,) [m] ego half-width
    sep_rot: np.ndarray  # (R,) bool: the ego box turns with the heading (False: fixed t0 axes, centre rule)
    sep_on: np.ndarray  # (R,) bool
    dir_d: np.ndarray  # (D, 2) unit divider direction, aligned with the iterate's heading
    dir_tan: np.ndarray  # (D,) tan of the allowed heading error
    dir_on: np.ndarray  # (D,) bool
    heading: np.ndarray  # (T, 2) unit heading of the iterate's poses (held while stopped)


def fractions(substeps: int) -> np.ndarray:
    """(S+1,) pose fractions of an interval. Both ends, each with the interval's heading: along a fixed
    separating axis the gap is linear in between, so the turn at a waypoint cannot hide a collision."""
    return np.arange(0, substeps + 1) / substeps


@njit(cache=True)
def _unit_headings(plan, stationary):  # pragma: no cover (compiled)
    T = plan.shape[0]
    u = np.empty((T, 2))
    hx, hy, px, py = 1.0, 0.0, 0.0, 0.0
    for t in range(T):
        dx, dy = plan[t, 0] - px, plan[t, 1] - py
        n = np.sqrt(dx * dx + dy * dy)
        if n >= stationary:
            hx, hy = dx / n, dy / n
        u[t, 0], u[t, 1] = hx, hy
        px, py = plan[t, 0], plan[t, 1]
    return u


def iterate_headings(plan: np.ndarray) -> np.ndarray:
    """(T, 2) unit heading of each pose of the iterate (the segment's direction, held while stopped)."""
    return _unit_headings(np.ascontiguousarray(plan, np.float64).reshape(-1, 2), STATIONARY)


@lru_cache(maxsize=64)
def _round_steps(horizon: int, substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S+1,) pose fractions, (T, S+1) solver pose times [steps since t0] and which of them are after t0
    (read-only, once per layout)."""
    alpha = fractions(substeps)
    times = np.arange(horizon)[:, None] + alpha[None]
    out = alpha, times, times > 0  # the t0 pose itself is not constrained
    for a in out:
        a.flags.writeable = False
    return out


def _agent_poses(prep: Prepared, alpha: np.ndarray) -> tuple[np.ndarray, ...]:
    """The kept tracks at the solver poses: centres (A, P, 2) (linear between steps), yaws (A, P) (the
    step's), half lengths and widths (A,); plan-independent, once per scene."""
    key = ("agent_poses", len(alpha))
    if key not in prep.cache:
        tr = prep.tracks
        prev, nxt = tr.centers[:, :-1], tr.centers[:, 1:]
        ac = prev[:, :, None] + alpha[None, None, :, None] * (nxt - prev)[:, :, None]  # (A, T, S, 2)
        ay = np.repeat(tr.yaws[:, 1:, None], len(alpha), 2)
        n_a, P = len(tr), ac.shape[1] * ac.shape[2]
        prep.cache[key] = (ac.reshape(n_a, P, 2), ay.reshape(n_a, P), 0.5 * tr.sizes[:, 0], 0.5 * tr.sizes[:, 1])
    return prep.cache[key]


def _direction_allowed(prep: Prepared, T: int, cfg) -> tuple[np.ndarray, np.ndarray]:
    """Per interval (T,) whether the allowed heading error (the threshold less the t0 barrier bound and the
    buffer) leaves a cone, and the tangent of that error; plan-independent, once per scene."""
    key = ("direction_allowed", T)
    if key not in prep.cache:
        bound = barrier_bound(prep.h0_direction if np.isfinite(prep.h0_direction) else 0.0,
                              np.arange(1, T + 1), cfg)
        allowed = cfg.max_heading_error - np.broadcast_to(bound, (T,)) - cfg.solver_buffer
        prep.cache[key] = (allowed < np.pi / 2 - 1e-3, np.tan(np.maximum(allowed, 0.0)))
    return prep.cache[key]


def _starts(prep: Prepared, name: str, mp) -> np.ndarray:
    """(E + 1,) first point index of each polyline of `mp` (stored contiguously) and N, once per scene."""
    key = ("starts", name)
    if key not in prep.cache:
        e = mp.element
        prep.cache[key] = np.append(np.flatnonzero(np.r_[True, e[1:] != e[:-1]]), len(e)).astype(np.int64)
    return prep.cache[key]


def _cached_bound(prep: Prepared, key: tuple, h0: np.ndarray, times: np.ndarray, cfg) -> np.ndarray:
    """barrier_bound(h0, times) as a contiguous array, once per scene (plan-independent)."""
    key = key + (cfg.t0_relaxation, cfg.barrier_rate)
    if key not in prep.cache:
        prep.cache[key] = np.ascontiguousarray(np.broadcast_to(barrier_bound(h0, times, cfg),
                                                                np.broadcast_shapes(h0.shape, times.shape)))
    return prep.cache[key]


def linearize(prep: Prepared, plan: np.ndarray, cfg, layout: Layout) -> Rows:
    inp = prep.inp
    ego = inp.ego
    T, S = layout.horizon, layout.poses
    u = iterate_headings(plan)
    alpha, times, later = _round_steps(T, layout.substeps)
    pos, ctr, yaw = solver_poses(np.ascontiguousarray(plan, np.float64).reshape(-1, 2), u, alpha,
                                 float(ego.rear_axle_to_center))  # (T, S+1, ...)
    hl, hw = ego.length / 2, ego.width / 2
    buf = cfg.solver_buffer
    P = T * S

    # the rows of every separation slot, agents first: the slots' arrays below are views into them
    Ca, Cb = layout.agent_slots, layout.boundary_slots
    sep_a = np.zeros(((Ca + Cb) * P, 2))
    sep_o = np.zeros((Ca + Cb) * P)
    sep_hl = np.full((Ca + Cb) * P, hl)
    sep_hw = np.full((Ca + Cb) * P, hw)
    sep_rot = np.ones((Ca + Cb) * P, bool)
    sep_on = np.zeros((Ca + Cb) * P, bool)
    na = Ca * P

    # --- agents: per slot the track, per row the tighter of the inflated (barrier) and the real box ---
    tr = prep.tracks
    if cfg.agents and len(tr):
        centre = cfg.agent_rule == "centre"
        if centre:
            ihl, ihw, irot = cfg.agent_front_margin, cfg.agent_side_margin, False
        else:
            ihl, ihw, irot = hl + cfg.agent_front_margin, hw + cfg.agent_side_margin, True
        flat_c, flat_y, half_l, half_w = _agent_poses(prep, alpha)
        key = ("t0_axes", layout.substeps, cfg.agent_rule, cfg.agent_front_margin, cfg.agent_side_margin)
        if key not in prep.cache:  # the axes separating the ego standing at t0: the same for every iterate
            c0 = np.tile(np.array([ego.rear_axle_to_center, 0.0]), (P, 1))
            _, r_ax0, _, i_ax0 = agent_separation(c0, np.zeros(P), flat_c, flat_y, half_l, half_w, hl, hw, ihl,
                                                  ihw, centre, flat_c, flat_c, False)  # (t0 axes unread here)
            prep.cache[key] = (r_ax0, i_ax0)
        real_ax0, infl_ax0 = prep.cache[key]
        real, real_ax, infl, infl_ax = agent_separation(
            ctr.reshape(P, 2), yaw.reshape(P), flat_c, flat_y, half_l, half_w, hl, hw, ihl, ihw, centre, real_ax0,
            infl_ax0, True)
        # per row the tighter of the real and the inflated requirement; the agents with the least slack first
        bound = _cached_bound(prep, ("agent_bound", layout.substeps), prep.h0_inflated[:, None], times.reshape(1, P),
                              cfg)  # (A, P)
        use_real, worst = agent_choice(real, infl, bound, buf)
        order = np.argsort(worst)[:Ca]
        agent_slots(order, use_real, real_ax, infl_ax, bound, flat_c, flat_y, half_l, half_w, buf, hl, hw, ihl, ihw,
                    irot, centre, later.reshape(P), sep_a[:na].reshape(Ca, P, 2), sep_o[:na].reshape(Ca, P),
                    sep_hl[:na].reshape(Ca, P), sep_hw[:na].reshape(Ca, P), sep_rot[:na].reshape(Ca, P),
                    sep_on[:na].reshape(Ca, P))

    # --- boundaries: per pose the nearest polylines' nearest points ---
    mp = prep.boundaries
    if cfg.boundary and mp.count:
        # nearest point of each polyline per pose (T S, E)
        per, best = nearest_per_polyline(ctr.reshape(P, 1, 2), yaw.reshape(P, 1), hl, hw, mp.points,
                                         _starts(prep, "boundaries", mp))
        bound = _cached_bound(prep, ("boundary_bound", layout.substeps), mp.h0[None, :], times.reshape(-1, 1),
                              cfg)  # (T S, E)
        # (T S, k) the nearest polylines first; contiguous whether or not the slice cuts (one compiled
        # signature, which the warm-up loads)
        rank = np.ascontiguousarray(np.argsort(per - bound, axis=-1)[:, :Cb])
        # the local half-plane of the polyline, on the side the ego started from: a plan that has already
        # crossed is pulled back rather than pushed on (the point's own gradient would point away)
        boundary_slots(rank, best, bound, mp.points, mp.normals, cfg.boundary_margin, buf,
                       sep_a[na:].reshape(Cb, P, 2), sep_o[na:].reshape(Cb, P))
        sep_on[na:na + rank.shape[1] * P] = np.tile(later.reshape(P), rank.shape[1])

    # --- direction: dividers near the poses of each interval ---
    Cd = layout.divider_slots
    dir_d = np.zeros((Cd, T, 2))
    dir_tan = np.zeros((Cd, T))
    dir_on = np.zeros((Cd, T), bool)
    dv = prep.dividers
    if cfg.direction and dv.count:
        allowed_ok, allowed_tan = _direction_allowed(prep, T, cfg)
        # per interval (its sub-steps together) and divider: the nearest point (T, E)
        per_all, arg_all = nearest_per_polyline(ctr, yaw, hl, hw, dv.points, _starts(prep, "dividers", dv))
        # (T, k) the nearest dividers of each interval; contiguous whether or not the slice cuts (one
        # compiled signature, which the warm-up loads)
        cand = np.ascontiguousarray(np.argsort(per_all, axis=1)[:, :Cd])
        divider_slots(per_all, arg_all, cand, dv.tangents, u, cfg.divider_radius + 0.5, allowed_ok, allowed_tan,
                      dir_d, dir_tan, dir_on)

    return Rows(sep_a=sep_a, sep_o=sep_o, sep_hl=sep_hl, sep_hw=sep_hw, sep_rot=sep_rot, sep_on=sep_on,
                dir_d=dir_d.reshape(-1, 2), dir_tan=dir_tan.reshape(-1), dir_on=dir_on.reshape(-1), heading=u)
