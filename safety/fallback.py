"""The emergency-braking profile along the raw path, jerk-limited so that it stays drivable.

Discretised like the verifier (safety.kinematics): a_t = max(a_{t-1} - max_jerk dt, -decel), v_t = max(v_{t-1} +
a_t dt, 0), distance v_t dt per step; the positions follow the raw path (origin first) and stop at its end.
"""

from __future__ import annotations

import numpy as np


def braking_plan(plan: np.ndarray, dt: float, speed0: float, decel: float, accel0: float = 0.0,
                 max_jerk: float = np.inf) -> np.ndarray:
    """(T, 2) [m] rear-axle positions on the raw path, braking from speed0 towards `decel`."""
    plan = np.asarray(plan, np.float64)
    T = len(plan)
    path = np.vstack([np.zeros((1, 2)), plan])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s_path = np.concatenate([[0.0], np.cumsum(seg)])
    if s_path[-1] <= 1e-9:
        return np.zeros((T, 2))
    v, a, s = speed0, min(accel0, 0.0), 0.0
    dist = np.empty(T)
    for t in range(T):
        a = max(a - max_jerk * dt, -decel)
        v_new = max(v + a * dt, 0.0)
        s += v_new * dt
        v = v_new
        dist[t] = s
    dist = np.minimum(dist, s_path[-1])
    keep = np.concatenate([[True], seg > 1e-9])
    sp_, pp = s_path[keep], path[keep]
    return np.stack([np.interp(dist, sp_, pp[:, 0]), np.interp(dist, sp_, pp[:, 1])], 1)
