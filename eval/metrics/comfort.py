"""Comfort of a plan: peak longitudinal acceleration, jerk and lateral acceleration, and nuPlan's bounds.

From the waypoints alone (t0 state optional): speed v_t = |p_t - p_{t-1}| / dt with p_0 the origin,
longitudinal acceleration (v_t - v_{t-1}) / dt (v_0 = the t0 speed when given, else the first step is
dropped), jerk its difference / dt, yaw rate from the plan headings (eval.metrics.plan_geometry), lateral
acceleration v_t * yaw_rate_t. Peaks are maxima of absolute values over the horizon.
"""

from __future__ import annotations

import numpy as np

from eval.metrics.plan_geometry import plan_headings
from vad.conventions import DT


def comfort(
    plan: np.ndarray,
    dt: float = DT,
    speed0: float | None = None,
    bounds: tuple[float, float, float, float] = (-4.05, 2.40, 4.89, 4.13),
) -> dict[str, float]:
    """{max_abs_accel [m/s^2], max_abs_jerk [m/s^3], max_abs_lat_accel [m/s^2], comfortable (0/1)}.

    bounds: (min_lon_accel, max_lon_accel, max_abs_lat_accel, max_abs_jerk), nuPlan's by default.
    """
    plan = np.asarray(plan, dtype=np.float64)
    steps = np.diff(np.vstack([np.zeros((1, 2)), plan]), axis=0)
    speed = np.linalg.norm(steps, axis=1) / dt  # (T,)
    v = np.concatenate([[speed0], speed]) if speed0 is not None else speed
    accel = np.diff(v) / dt
    jerk = np.diff(accel) / dt
    yaw = np.unwrap(np.concatenate([[0.0], plan_headings(plan)]))
    lat = speed * np.diff(yaw) / dt

    def peak(x: np.ndarray) -> float:
        return float(np.max(np.abs(x))) if len(x) else 0.0

    lo, hi, lat_max, jerk_max = bounds
    ok = (
        (len(accel) == 0 or (accel.min() >= lo and accel.max() <= hi))
        and peak(lat) <= lat_max
        and peak(jerk) <= jerk_max
    )
    return {
        "max_abs_accel": peak(accel),
        "max_abs_jerk": peak(jerk),
        "max_abs_lat_accel": peak(lat),
        "comfortable": float(ok),
    }
