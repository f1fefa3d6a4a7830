"""Planners of the highway-env benchmark, (T, 2) [m] plans in the ego frame (origin: the ego's centre).

- `idm`: lane keeping along the route's lane centre at the IDM speed against the nearest vehicle ahead on
  the route (within `LEADER_LATERAL` of it), the acceleration held over the horizon;
- `constant_velocity`: straight on along the heading at the current speed.
"""

from __future__ import annotations

import math

import numpy as np

from vad.conventions import DT, T_FUTURE
from vad.sim.scene_view import world_to_ego

PLANNERS = ("idm", "constant_velocity")
LEADER_LATERAL = 2.5  # [m] a vehicle this close to the route's centre line counts as a leader
IDM = {"a_max": 3.0, "b_comf": 5.0, "gap0": 5.0, "headway": 1.5, "delta": 4.0}  # [m/s^2], [m], [s]


def idm_accel(v: float, v0: float, gap: float | None, v_lead: float) -> float:
    """Intelligent Driver Model acceleration [m/s^2]; gap [m] bumper to bumper (None: free road)."""
    free = 1.0 - (v / max(v0, 0.1)) ** IDM["delta"]
    if gap is None:
        return IDM["a_max"] * free
    s_star = IDM["gap0"] + v * IDM["headway"] + v * (v - v_lead) / (2.0 * math.sqrt(IDM["a_max"] * IDM["b_comf"]))
    return IDM["a_max"] * (free - (max(s_star, 0.0) / max(gap, 0.1)) ** 2)


def leader(route, ego, others) -> tuple[float | None, float]:
    """(gap [m], speed along the route [m/s]) of the nearest vehicle ahead on the route, or (None, 0)."""
    s_e, _ = route.project(ego.position)
    best: tuple[float | None, float] = (None, 0.0)
    for v in others:
        s, lat = route.project(v.position)
        gap = s - s_e - 0.5 * (ego.LENGTH + v.LENGTH)
        if abs(lat) <= LEADER_LATERAL and s > s_e and (best[0] is None or gap < best[0]):
            best = (gap, float(v.speed * math.cos(v.heading - ego.heading)))
    return best


def idm_plan(route, ego, others, v0: float, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    gap, v_lead = leader(route, ego, others)
    v = float(ego.speed)
    a = idm_accel(v, v0, gap, v_lead)
    s, _ = route.project(ego.position)
    pts = np.zeros((steps, 2))
    for k in range(steps):
        v_next = max(v + a * dt, 0.0)
        s += 0.5 * (v + v_next) * dt
        v = v_next
        pts[k] = route.point(s)
    return world_to_ego(pts, float(ego.position[0]), float(ego.position[1]), float(ego.heading))


def constant_velocity_plan(ego, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    t = dt * np.arange(1, steps + 1)
    return np.stack([float(ego.speed) * t, np.zeros(steps)], axis=1)
