"""Linearised kinematic rows for the QP, in the segments dp_t = p_t - p_{t-1}, around the iterate.

Each row reads c . dp >= l (c over the 2T stacked segment coordinates). With u_t the iterate's heading of
pose t and n_t its left normal: speed v_t ~ u_t . dp_t / dt (exact at the iterate), progress u_{t-1} . dp_t >= 0
(no reversing), accel and jerk as differences of v (v_0 = ego speed, a_0 = ego accel), and heading change
theta_t - theta_{t-1} ~ c_t + n_t . dp_t / |dp_t| - n_{t-1} . dp_{t-1} / |dp_{t-1}| bounded by the iterate's
arc times min(max_curvature, max_lat_accel / v^2). Rows order: speed T, progress T, accel 2T, jerk 2T, curvature 2T.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from safety.kinematics import MIN_ARC
from safety.poses import STATIONARY

ROWS_PER_STEP = 8


@njit(cache=True)
def _rows_kernel(plan, u, dt, speed0, accel0, max_speed, min_accel, max_accel, max_jerk, max_curvature,
                 max_lat_accel, buf, stationary, min_arc):  # pragma: no cover (compiled)
    T = plan.shape[0]
    C = np.zeros((ROWS_PER_STEP * T, 2 * T))
    lo = np.full(ROWS_PER_STEP * T, -np.inf)
    length = np.empty(T)
    for t in range(T):
        px, py = (plan[t - 1, 0], plan[t - 1, 1]) if t else (0.0, 0.0)
        sx, sy = plan[t, 0] - px, plan[t, 1] - py
        length[t] = np.sqrt(sx * sx + sy * sy)
    V = np.zeros((T, 2 * T))  # v_t = V @ dp
    Acc = np.zeros((T, 2 * T))  # a_t = Acc @ dp + acc0
    Jrk = np.zeros((T, 2 * T))
    acc0 = np.zeros(T)
    jrk0 = np.zeros(T)
    for t in range(T):
        V[t, 2 * t], V[t, 2 * t + 1] = u[t, 0] / dt, u[t, 1] / dt
    for t in range(T):
        for j in range(2 * T):
            Acc[t, j] = V[t, j] / dt - (V[t - 1, j] / dt if t else 0.0)
        acc0[t] = -speed0 / dt if t == 0 else 0.0
    for t in range(T):
        for j in range(2 * T):
            Jrk[t, j] = (Acc[t, j] - (Acc[t - 1, j] if t else 0.0)) / dt
        jrk0[t] = (acc0[t] - (acc0[t - 1] if t else accel0)) / dt
    for t in range(T):
        for j in range(2 * T):
            C[t, j] = -V[t, j]  # speed
            C[2 * T + t, j] = Acc[t, j]  # accel
            C[3 * T + t, j] = -Acc[t, j]
            C[4 * T + t, j] = Jrk[t, j]  # jerk
            C[5 * T + t, j] = -Jrk[t, j]
        lo[t] = -max_speed + buf
        # progress along the previous heading
        C[T + t, 2 * t], C[T + t, 2 * t + 1] = (u[t - 1, 0], u[t - 1, 1]) if t else (1.0, 0.0)
        lo[T + t] = 0.0
        lo[2 * T + t] = min_accel + buf - acc0[t]
        lo[3 * T + t] = -max_accel + buf + acc0[t]
        lo[4 * T + t] = -max_jerk + buf - jrk0[t]
        lo[5 * T + t] = -max_jerk + buf + jrk0[t]
    # heading change: dtheta_t = c_t + G_t . dp, bounded by +-phi_t
    prev_theta, prev_len, prev_gx, prev_gy, prev_v = 0.0, 0.0, 0.0, 0.0, speed0
    for t in range(T):
        theta = np.arctan2(u[t, 1], u[t, 0])
        c = np.pi - np.mod(np.pi - (theta - prev_theta), 2 * np.pi)
        moving = length[t] >= stationary
        gx, gy = (-u[t, 1] / max(length[t], 0.1), u[t, 0] / max(length[t], 0.1)) if moving else (0.0, 0.0)
        arc = 0.5 * (length[t] + prev_len)
        v = length[t] / dt
        vbar = 0.5 * (v + prev_v)
        kappa = min(max_curvature, max_lat_accel / max(vbar**2, 1e-6))
        phi = max(arc * kappa - buf * 0.1, 0.0)
        r = 6 * T + t
        C[r, 2 * t], C[r, 2 * t + 1] = -gx, -gy  # phi - dtheta >= 0
        C[r + T, 2 * t], C[r + T, 2 * t + 1] = gx, gy  # phi + dtheta >= 0
        if t:
            C[r, 2 * t - 2], C[r, 2 * t - 1] = prev_gx, prev_gy
            C[r + T, 2 * t - 2], C[r + T, 2 * t - 1] = -prev_gx, -prev_gy
        if moving and arc >= min_arc:
            lo[r], lo[r + T] = c - phi, -phi - c
        prev_theta, prev_len, prev_gx, prev_gy, prev_v = theta, length[t], gx, gy, v
    return C, lo


def kinematic_rows(plan: np.ndarray, u: np.ndarray, dt: float, speed0: float, accel0: float, cfg
                   ) -> tuple[np.ndarray, np.ndarray]:
    """C (8T, 2T) and l (8T,); all l = -inf when kinematics are switched off."""
    T = len(plan)
    if not cfg.kinematics:
        return np.zeros((ROWS_PER_STEP * T, 2 * T)), np.full(ROWS_PER_STEP * T, -np.inf)
    return _rows_kernel(np.ascontiguousarray(plan, np.float64), np.ascontiguousarray(u, np.float64), float(dt),
                        float(speed0), float(accel0), float(cfg.max_speed), float(cfg.min_accel),
                        float(cfg.max_accel), float(cfg.max_jerk), float(cfg.max_curvature),
                        float(cfg.max_lat_accel), float(cfg.solver_buffer), float(STATIONARY), float(MIN_ARC))
