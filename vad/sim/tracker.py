"""Tracking a plan: pure pursuit for the steering, a P controller on the plan's speed profile for the pedal.

A plan is (T, 2) rear-axle waypoints at t = dt..T*dt after the time it was made, in the world frame; the
tracker is told how long ago that was and reads the target speed off the plan's timing there (each
interval's mean speed is its speed at the interval's midpoint), and the plan's acceleration (fed forward: a
P controller alone drove a braking plan at about half its deceleration).
"""

from __future__ import annotations

import math

import numpy as np

from vad.sim.bicycle import WHEELBASE, BicycleState

LOOKAHEAD_MIN = 3.0  # [m]
LOOKAHEAD_TIME = 0.8  # [s] lookahead distance = max(min, v * time)
SPEED_GAIN = 1.5  # [1/s] accel = gain * (v_target - v) + the plan's own acceleration


def plan_speeds(origin: np.ndarray, plan: np.ndarray, dt: float) -> np.ndarray:
    """(T,) [m/s] speed over each plan interval (origin -> p1, p1 -> p2, ...)."""
    pts = np.vstack([origin[None], plan])
    return np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt


def control(state: BicycleState, origin: np.ndarray, plan: np.ndarray, dt: float, age: float,
            wheelbase: float = WHEELBASE) -> tuple[float, float]:
    """(accel [m/s^2], steer [rad]) to follow `plan` (world frame, made `age` s ago at `origin`)."""
    speeds = plan_speeds(origin, plan, dt)
    mids = (np.arange(len(speeds)) + 0.5) * dt  # [s] each interval's mean speed is its speed at the midpoint
    v_target = float(np.interp(age, mids, speeds))
    j = int(np.clip(np.searchsorted(mids, age) - 1, 0, max(len(speeds) - 2, 0)))
    a_plan = float(speeds[j + 1] - speeds[j]) / dt if len(speeds) > 1 else 0.0  # [m/s^2] the plan's own
    accel = SPEED_GAIN * (v_target - state.v) + a_plan
    if v_target < 0.3 and state.v < 1.0:
        accel = min(accel, -2.0)  # hold the stop
    pts = np.vstack([origin[None], plan])
    # lookahead point: the first waypoint (or a point on the path's extension) farther than L from the ego
    L = max(LOOKAHEAD_MIN, state.v * LOOKAHEAD_TIME)
    rel = pts - np.array([state.x, state.y])
    c, s = math.cos(state.yaw), math.sin(state.yaw)
    local = np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)  # ego frame
    dist = np.linalg.norm(local, axis=1)
    ahead = np.flatnonzero((dist >= L) & (local[:, 0] > 0.0))
    if len(ahead):
        target = local[ahead[0]]
    else:
        d = pts[-1] - pts[-2] if np.linalg.norm(pts[-1] - pts[-2]) > 1e-3 else np.array([c, s])
        d = d / np.linalg.norm(d)
        far = pts[-1] + d * L
        r = far - np.array([state.x, state.y])
        target = np.array([c * r[0] + s * r[1], -s * r[0] + c * r[1]])
    ld2 = float(target @ target)
    if ld2 < 1e-6 or v_target < 0.05:
        return accel, 0.0
    curvature = 2.0 * target[1] / ld2
    return accel, math.atan(wheelbase * curvature)
