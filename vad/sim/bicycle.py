"""The ego's motion model: a kinematic bicycle about the rear axle, stepped at the simulator's 10 Hz."""

from __future__ import annotations

import math
from dataclasses import dataclass

WHEELBASE = 2.588  # [m] the nuScenes ego vehicle (Renault Zoe)
MAX_STEER = 0.6  # [rad] front wheel angle limit
MAX_ACCEL = 3.0  # [m/s^2]
MAX_DECEL = 8.0  # [m/s^2] braking limit (positive)


@dataclass(frozen=True)
class BicycleState:
    x: float  # [m] world, rear-axle centre
    y: float  # [m]
    yaw: float  # [rad]
    v: float  # [m/s] >= 0 (no reversing)


def step(state: BicycleState, accel: float, steer: float, dt: float, wheelbase: float = WHEELBASE) -> BicycleState:
    """One explicit step: accel [m/s^2] and front wheel angle steer [rad] clipped to the limits."""
    a = min(max(accel, -MAX_DECEL), MAX_ACCEL)
    delta = min(max(steer, -MAX_STEER), MAX_STEER)
    v = max(state.v + a * dt, 0.0)
    v_mid = 0.5 * (state.v + v)
    yaw = state.yaw + v_mid * math.tan(delta) / wheelbase * dt
    h = 0.5 * (state.yaw + yaw)
    return BicycleState(state.x + v_mid * math.cos(h) * dt, state.y + v_mid * math.sin(h) * dt,
                        math.atan2(math.sin(yaw), math.cos(yaw)), v)
