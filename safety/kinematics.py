"""Kinematic quantities of a plan and the check against the limits (speed, accel, jerk, curvature, ...).

Discretisation (see safety.poses): v_t = |p_t - p_{t-1}| / dt with v_0 the ego speed; a_t = (v_t - v_{t-1})/dt
with a_0 the ego accel for the jerk; heading change between poses over the arc between segment midpoints
(half the first segment from t0) gives the curvature, checked where that arc is >= MIN_ARC (heading noise
over shorter arcs is not curvature); lateral acceleration = mean speed^2 * curvature. Backward motion
shorter than STATIONARY per step is standstill jitter (real logs), not reversing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from safety.poses import STATIONARY

MIN_ARC = 0.5  # [m] curvature is only defined (and checked) over arcs at least this long


@dataclass(frozen=True)
class Profile:
    speed: np.ndarray  # (T,) [m/s]
    accel: np.ndarray  # (T,) [m/s^2]
    jerk: np.ndarray  # (T,) [m/s^3]
    curvature: np.ndarray  # (T,) [1/m], absolute
    lat_accel: np.ndarray  # (T,) [m/s^2], absolute
    progress: np.ndarray  # (T,) [m] segment length along the previous heading (negative = reversing)


@njit(cache=True)
def _profile_kernel(plan, dt, speed0, accel0, stationary, min_arc):  # pragma: no cover (compiled)
    T = plan.shape[0]
    speed, accel, jerk = np.empty(T), np.empty(T), np.empty(T)
    curvature, lat, progress = np.empty(T), np.empty(T), np.empty(T)
    v_prev, a_prev, yaw_prev, len_prev = speed0, accel0, 0.0, 0.0
    for t in range(T):
        px, py = (plan[t - 1, 0], plan[t - 1, 1]) if t else (0.0, 0.0)
        sx, sy = plan[t, 0] - px, plan[t, 1] - py
        length = np.sqrt(sx * sx + sy * sy)
        speed[t] = length / dt
        accel[t] = (speed[t] - v_prev) / dt
        jerk[t] = (accel[t] - a_prev) / dt
        yaw = np.arctan2(sy, sx) if length >= stationary else yaw_prev  # held while stopped
        dyaw = abs(np.pi - np.mod(np.pi - (yaw - yaw_prev), 2 * np.pi))
        arc = 0.5 * (length + len_prev)
        curvature[t] = dyaw / max(arc, 1e-9) if length >= stationary and arc >= min_arc else 0.0
        vbar = 0.5 * (speed[t] + v_prev)
        lat[t] = vbar**2 * curvature[t]
        progress[t] = sx * np.cos(yaw_prev) + sy * np.sin(yaw_prev)
        v_prev, a_prev, yaw_prev, len_prev = speed[t], accel[t], yaw, length
    return speed, accel, jerk, curvature, lat, progress


def profile(plan: np.ndarray, dt: float, speed0: float, accel0: float = 0.0) -> Profile:
    """The plan's kinematic quantities (one compiled loop; the discretisation above)."""
    return Profile(*_profile_kernel(np.ascontiguousarray(plan, np.float64).reshape(-1, 2), float(dt), float(speed0),
                                    float(accel0), float(STATIONARY), float(MIN_ARC)))


def _limits(p: Profile, cfg) -> list[tuple[float, float, bool, str]]:
    """(worst value, limit, upper limit?, message) for every limit but reversing."""
    v, a_max, a_min = p.speed.max(), p.accel.max(), p.accel.min()
    j, k, lat = np.abs(p.jerk).max(), p.curvature.max(), p.lat_accel.max()
    return [(v, cfg.max_speed, True, f"speed {v:.2f} > {cfg.max_speed} m/s"),
            (a_max, cfg.max_accel, True, f"accel {a_max:.2f} > {cfg.max_accel} m/s^2"),
            (a_min, cfg.min_accel, False, f"accel {a_min:.2f} < {cfg.min_accel} m/s^2"),
            (j, cfg.max_jerk, True, f"|jerk| {j:.2f} > {cfg.max_jerk} m/s^3"),
            (k, cfg.max_curvature, True, f"curvature {k:.3f} > {cfg.max_curvature} 1/m"),
            (lat, cfg.max_lat_accel, True, f"lateral accel {lat:.2f} > {cfg.max_lat_accel} m/s^2")]


def _broken(value: float, limit: float, upper: bool, tol: float) -> bool:
    return value > limit + tol if upper else value < limit - tol


def _reversing(p: Profile, tol: float) -> bool:
    return bool((p.progress < -max(tol, STATIONARY)).any())  # standstill jitter below STATIONARY is not reversing


def kinematic_violations(plan: np.ndarray, dt: float, speed0: float, accel0: float, cfg, tol: float) -> list[str]:
    """Names of the limits the plan breaks (empty = kinematically feasible). `cfg`: a FilterConfig."""
    p = profile(plan, dt, speed0, accel0)
    if len(p.speed) == 0:
        return []
    out = [msg for value, limit, upper, msg in _limits(p, cfg) if _broken(value, limit, upper, tol)]
    if _reversing(p, tol):
        out.append("reversing")
    return out


def kinematic_excess(plan: np.ndarray, dt: float, speed0: float, accel0: float, cfg, tol: float) -> float:
    """The largest excess over a kinematic limit as a fraction of that limit (0 where every limit holds
    within `tol`; inf for reversing): how far from drivable a plan is, for ranking plans that break one."""
    p = profile(plan, dt, speed0, accel0)
    if len(p.speed) == 0:
        return 0.0
    if _reversing(p, tol):
        return math.inf
    return max([abs(value - limit) / max(abs(limit), 1e-9) for value, limit, upper, _ in _limits(p, cfg)
                if _broken(value, limit, upper, tol)], default=0.0)
