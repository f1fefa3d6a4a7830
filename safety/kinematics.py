"""Kinematic quantities of a plan and the check against the limits (speed, accel, jerk, curvature, ...).

Discretisation (see safety.poses): v_t = |p_t - p_{t-1}| / dt with v_0 the ego speed; a_t = (v_t - v_{t-1})/dt
with a_0 the ego accel for the jerk; heading change between poses over the arc between segment midpoints
(half the first segment from t0) gives the curvature, checked where that arc is >= MIN_ARC (heading noise
over shorter arcs is not curvature); lateral acceleration = mean speed^2 * curvature. Backward motion
shorter than STATIONARY per step is standstill jitter (real logs), not reversing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safety.poses import STATIONARY, headings, segments, wrap_angle

MIN_ARC = 0.5  # [m] curvature is only defined (and checked) over arcs at least this long


@dataclass(frozen=True)
class Profile:
    speed: np.ndarray  # (T,) [m/s]
    accel: np.ndarray  # (T,) [m/s^2]
    jerk: np.ndarray  # (T,) [m/s^3]
    curvature: np.ndarray  # (T,) [1/m], absolute
    lat_accel: np.ndarray  # (T,) [m/s^2], absolute
    progress: np.ndarray  # (T,) [m] segment length along the previous heading (negative = reversing)


def profile(plan: np.ndarray, dt: float, speed0: float, accel0: float = 0.0) -> Profile:
    seg = segments(plan)
    length = np.linalg.norm(seg, axis=1)
    speed = length / dt
    v = np.concatenate([[speed0], speed])
    accel = np.diff(v) / dt
    jerk = np.diff(np.concatenate([[accel0], accel])) / dt
    yaw = headings(plan)
    yaw_prev = np.concatenate([[0.0], yaw[:-1]])
    dyaw = np.abs(wrap_angle(yaw - yaw_prev))
    arc = 0.5 * (length + np.concatenate([[0.0], length[:-1]]))
    curvature = np.where((length >= STATIONARY) & (arc >= MIN_ARC), dyaw / np.maximum(arc, 1e-9), 0.0)
    vbar = 0.5 * (v[1:] + v[:-1])
    lat = vbar**2 * curvature
    progress = seg[:, 0] * np.cos(yaw_prev) + seg[:, 1] * np.sin(yaw_prev)
    return Profile(speed, accel, jerk, curvature, lat, progress)


def kinematic_violations(plan: np.ndarray, dt: float, speed0: float, accel0: float, cfg, tol: float) -> list[str]:
    """Names of the limits the plan breaks (empty = kinematically feasible). `cfg`: a FilterConfig."""
    p = profile(plan, dt, speed0, accel0)
    out = []
    if (p.speed > cfg.max_speed + tol).any():
        out.append(f"speed {p.speed.max():.2f} > {cfg.max_speed} m/s")
    if (p.accel > cfg.max_accel + tol).any():
        out.append(f"accel {p.accel.max():.2f} > {cfg.max_accel} m/s^2")
    if (p.accel < cfg.min_accel - tol).any():
        out.append(f"accel {p.accel.min():.2f} < {cfg.min_accel} m/s^2")
    if (np.abs(p.jerk) > cfg.max_jerk + tol).any():
        out.append(f"|jerk| {np.abs(p.jerk).max():.2f} > {cfg.max_jerk} m/s^3")
    if (p.curvature > cfg.max_curvature + tol).any():
        out.append(f"curvature {p.curvature.max():.3f} > {cfg.max_curvature} 1/m")
    if (p.lat_accel > cfg.max_lat_accel + tol).any():
        out.append(f"lateral accel {p.lat_accel.max():.2f} > {cfg.max_lat_accel} m/s^2")
    if (p.progress < -max(tol, STATIONARY)).any():  # standstill jitter below STATIONARY is not reversing
        out.append("reversing")
    return out
