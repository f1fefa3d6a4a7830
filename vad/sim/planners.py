"""Planners of the closed loop: each maps what it sees at a replanning step to a (T, 2) [m] ego-frame plan.

- `privileged`: route following on the GT world: the route's lane centreline from the ego's projection on
  it, at the speed the world's own IDM gives the ego against the traffic ahead (vad.sim.traffic), held
  over the horizon (speed >= 0, capped at the route's desired speed);
- `constant_velocity`: straight on along the current heading at the current speed.
- `vad`: the trained network on freshly rendered camera images (vad.sim.vad_planner; needs a checkpoint).
`make_planner(name, ckpt=..., scene=..., ground_seed=...)` lists the valid names on a wrong one.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vad.conventions import DT, T_FUTURE
from vad.sim.scene_view import world_to_ego

PLANNERS = ("privileged", "constant_velocity", "vad")

Planner = Callable[..., np.ndarray]


def constant_velocity(traffic, view, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    t = dt * np.arange(1, steps + 1)
    return np.stack([view.speed * t, np.zeros(steps)], axis=1)


def privileged(traffic, view, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    e = traffic.ego
    agent = traffic.agents[e]
    path = agent.path
    s, v = float(traffic.s[e]), float(view.speed)
    a = float(traffic.ego_idm_accel)
    pts = np.zeros((steps, 2))
    for k in range(steps):
        v_next = min(max(v + a * dt, 0.0), max(agent.v_desired, v))
        s += 0.5 * (v + v_next) * dt
        v = v_next
        x, y, _ = path.pose1(s)
        pts[k] = (x, y)
    st = traffic.ego_state
    return world_to_ego(pts, st.x, st.y, st.yaw)


def make_planner(name: str, ckpt: str | None = None, scene=None, ground_seed: int = 0) -> Planner:
    if name == "vad":
        if not ckpt:
            raise ValueError("planner 'vad' needs a checkpoint (--ckpt)")
        from vad.sim.vad_planner import VadPlanner

        return VadPlanner(ckpt, scene, ground_seed)
    if name == "privileged":
        return privileged
    if name == "constant_velocity":
        return constant_velocity
    raise ValueError(f"unknown closed-loop planner {name!r}; valid choices: {', '.join(PLANNERS)}")
