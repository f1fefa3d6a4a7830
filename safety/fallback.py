"""The emergency-braking profile: brake at `fallback_decel` along the raw path until stopped."""

from __future__ import annotations

import numpy as np


def braking_plan(plan: np.ndarray, dt: float, speed0: float, decel: float) -> np.ndarray:
    """(T, 2) [m] rear-axle positions on the raw path (origin first), braking from speed0 at `decel`."""
    plan = np.asarray(plan, np.float64)
    T = len(plan)
    path = np.vstack([np.zeros((1, 2)), plan])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s_path = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(1, T + 1) * dt
    t_stop = speed0 / decel if decel > 0 else np.inf
    tc = np.minimum(t, t_stop)
    s = speed0 * tc - 0.5 * decel * tc**2  # (T,) [m] distance travelled
    if s_path[-1] <= 1e-9:
        return np.zeros((T, 2))
    s = np.minimum(s, s_path[-1])
    keep = np.concatenate([[True], seg > 1e-9])
    sp_, pp = s_path[keep], path[keep]
    return np.stack([np.interp(s, sp_, pp[:, 0]), np.interp(s, sp_, pp[:, 1])], 1)
