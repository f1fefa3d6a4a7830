"""Linearised kinematic rows for the QP, in the segments dp_t = p_t - p_{t-1}, around the iterate.

Each row reads c . dp >= l (c over the 2T stacked segment coordinates). With u_t the iterate's heading of
pose t and n_t its left normal: speed v_t ~ u_t . dp_t / dt (exact at the iterate), progress u_{t-1} . dp_t >= 0
(no reversing), accel and jerk as differences of v (v_0 = ego speed, a_0 = ego accel), and heading change
theta_t - theta_{t-1} ~ c_t + n_t . dp_t / |dp_t| - n_{t-1} . dp_{t-1} / |dp_{t-1}| bounded by the iterate's
arc times min(max_curvature, max_lat_accel / v^2). Rows order: speed T, progress T, accel 2T, jerk 2T, curvature 2T.
"""

from __future__ import annotations

import numpy as np

from safety.kinematics import MIN_ARC
from safety.poses import STATIONARY, segments

ROWS_PER_STEP = 8


def kinematic_rows(plan: np.ndarray, u: np.ndarray, dt: float, speed0: float, accel0: float, cfg
                   ) -> tuple[np.ndarray, np.ndarray]:
    """C (8T, 2T) and l (8T,); all l = -inf when kinematics are switched off."""
    T = len(plan)
    C = np.zeros((ROWS_PER_STEP * T, 2 * T))
    lo = np.full(ROWS_PER_STEP * T, -np.inf)
    if not cfg.kinematics:
        return C, lo
    buf = cfg.solver_buffer
    seg = segments(plan)
    length = np.linalg.norm(seg, axis=1)
    moving = length >= STATIONARY
    u_prev = np.vstack([[1.0, 0.0], u[:-1]])
    V = np.zeros((T, 2 * T))  # v_t = V @ dp
    for t in range(T):
        V[t, 2 * t:2 * t + 2] = u[t] / dt
    Acc = np.zeros((T, 2 * T))  # a_t = Acc @ dp + acc0
    acc0 = np.zeros(T)
    for t in range(T):
        Acc[t] = V[t] / dt - (V[t - 1] / dt if t else 0.0)
        acc0[t] = -speed0 / dt if t == 0 else 0.0
    Jrk = np.zeros((T, 2 * T))
    jrk0 = np.zeros(T)
    for t in range(T):
        Jrk[t] = (Acc[t] - (Acc[t - 1] if t else 0.0)) / dt
        jrk0[t] = (acc0[t] - (acc0[t - 1] if t else accel0)) / dt
    r = 0
    C[r:r + T] = -V  # speed
    lo[r:r + T] = -cfg.max_speed + buf
    r += T
    for t in range(T):  # progress along the previous heading
        C[r + t, 2 * t:2 * t + 2] = u_prev[t]
    lo[r:r + T] = 0.0
    r += T
    C[r:r + T], lo[r:r + T] = Acc, cfg.min_accel + buf - acc0
    r += T
    C[r:r + T], lo[r:r + T] = -Acc, -cfg.max_accel + buf + acc0
    r += T
    C[r:r + T], lo[r:r + T] = Jrk, -cfg.max_jerk + buf - jrk0
    r += T
    C[r:r + T], lo[r:r + T] = -Jrk, -cfg.max_jerk + buf + jrk0
    r += T
    # heading change: dtheta_t = c_t + G_t . dp
    theta = np.arctan2(u[:, 1], u[:, 0])
    theta_prev = np.concatenate([[0.0], theta[:-1]])
    c = np.pi - np.mod(np.pi - (theta - theta_prev), 2 * np.pi)
    n = np.stack([-u[:, 1], u[:, 0]], 1)
    g = np.where(moving[:, None], n / np.maximum(length, 0.1)[:, None], 0.0)
    G = np.zeros((T, 2 * T))
    for t in range(T):
        G[t, 2 * t:2 * t + 2] = g[t]
        if t:
            G[t, 2 * t - 2:2 * t] = -g[t - 1]
    arc = 0.5 * (length + np.concatenate([[0.0], length[:-1]]))
    v = np.concatenate([[speed0], length / dt])
    vbar = 0.5 * (v[1:] + v[:-1])
    kappa = np.minimum(cfg.max_curvature, cfg.max_lat_accel / np.maximum(vbar**2, 1e-6))
    phi = np.maximum(arc * kappa - buf * 0.1, 0.0)
    active = moving & (arc >= MIN_ARC)
    C[r:r + T] = -G  # phi - dtheta >= 0
    lo[r:r + T] = np.where(active, c - phi, -np.inf)
    r += T
    C[r:r + T] = G  # phi + dtheta >= 0
    lo[r:r + T] = np.where(active, -phi - c, -np.inf)
    return C, lo
