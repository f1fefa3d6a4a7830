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


@njit(cache=True)
def _extremes_kernel(speed, accel, jerk, curvature, lat, progress):  # pragma: no cover (compiled)
    """max speed, max accel, min accel, max |jerk|, max curvature, max lateral accel: numpy's max / min (a
    NaN anywhere gives NaN); and the smallest progress that is a number (NaN only where none is)."""
    v, a_max, a_min, j, k, la, prog = speed[0], accel[0], accel[0], abs(jerk[0]), curvature[0], lat[0], progress[0]
    for t in range(1, speed.shape[0]):
        v = v if v >= speed[t] or v != v else speed[t]
        a_max = a_max if a_max >= accel[t] or a_max != a_max else accel[t]
        a_min = a_min if a_min <= accel[t] or a_min != a_min else accel[t]
        j = j if j >= abs(jerk[t]) or j != j else abs(jerk[t])
        k = k if k >= curvature[t] or k != k else curvature[t]
        la = la if la >= lat[t] or la != la else lat[t]
        prog = progress[t] if progress[t] < prog or prog != prog else prog
    return v, a_max, a_min, j, k, la, prog


# (limit's FilterConfig field, upper limit?, message with the value and the limit)
_LIMITS = (("max_speed", True, "speed {:.2f} > {} m/s"), ("max_accel", True, "accel {:.2f} > {} m/s^2"),
           ("min_accel", False, "accel {:.2f} < {} m/s^2"), ("max_jerk", True, "|jerk| {:.2f} > {} m/s^3"),
           ("max_curvature", True, "curvature {:.3f} > {} 1/m"),
           ("max_lat_accel", True, "lateral accel {:.2f} > {} m/s^2"))


def _limits(p: Profile, cfg) -> tuple[list[tuple[float, float, bool, str]], float]:
    """(worst value, limit, upper limit?, message format) for every limit but reversing, and the smallest
    progress along the previous heading [m] (reversing)."""
    *worst, prog = _extremes_kernel(p.speed, p.accel, p.jerk, p.curvature, p.lat_accel, p.progress)
    return [(value, getattr(cfg, name), upper, msg)
            for value, (name, upper, msg) in zip(worst, _LIMITS, strict=True)], prog


def _broken(value: float, limit: float, upper: bool, tol: float) -> bool:
    return value > limit + tol if upper else value < limit - tol


def _reversing(progress: float, tol: float) -> bool:
    return bool(progress < -max(tol, STATIONARY))  # standstill jitter below STATIONARY is not reversing


def kinematic_violations(plan: np.ndarray, dt: float, speed0: float, accel0: float, cfg, tol: float) -> list[str]:
    """Names of the limits the plan breaks (empty = kinematically feasible). `cfg`: a FilterConfig."""
    p = profile(plan, dt, speed0, accel0)
    if len(p.speed) == 0:
        return []
    limits, progress = _limits(p, cfg)
    out = [msg.format(value, limit) for value, limit, upper, msg in limits if _broken(value, limit, upper, tol)]
    if _reversing(progress, tol):
        out.append("reversing")
    return out


def kinematic_excess(plan: np.ndarray, dt: float, speed0: float, accel0: float, cfg, tol: float) -> float:
    """The largest excess over a kinematic limit as a fraction of that limit (0 where every limit holds
    within `tol`; inf for reversing): how far from drivable a plan is, for ranking plans that break one."""
    p = profile(plan, dt, speed0, accel0)
    if len(p.speed) == 0:
        return 0.0
    limits, progress = _limits(p, cfg)
    if _reversing(progress, tol):
        return math.inf
    return max([abs(value - limit) / max(abs(limit), 1e-9) for value, limit, upper, _ in limits
                if _broken(value, limit, upper, tol)], default=0.0)
