"""The synthetic world's traffic simulator with the ego taken out of its hands: `ReactiveTraffic`.

`vad.synth.simulate.Simulator` moves every vehicle along its route by IDM. Here the ego's pose comes from
the closed loop (the bicycle) instead: other vehicles and pedestrians see and react to where the ego really
is (IDM car following behind it, junction reservations, pedestrians pausing before it), and the ego's arc
length on its route is the projection of its real position, so route-based triggers keep working. The
ego's own IDM acceleration is still computed each step (`ego_idm_accel`) for the privileged planner.
"""

from __future__ import annotations

import math

import numpy as np

from vad.sim.bicycle import BicycleState
from vad.synth.simulate import SIM_DT, Simulator

ROUTE_TOLERANCE = 3.0  # [m] lateral distance from the route beyond which the ego makes no route progress


class ReactiveTraffic(Simulator):
    def __init__(self, agents, conflicts, ego_state: BicycleState):
        super().__init__(agents, conflicts)
        if self.ego is None:
            raise ValueError("the scene has no ego agent (Agent.ego=True)")
        self.ego_state = ego_state
        self.ego_idm_accel = 0.0  # [m/s^2] what the world's IDM would do with the ego at the last step
        self.t = 0.0  # [s]
        self.on_route = True  # the ego's last position lies within ROUTE_TOLERANCE of its route
        self.progress = 0.0  # [m] the ego's route progress: arc-length gains made while on its route

    def poses(self, t: float, s: np.ndarray | None = None, *args, **kwargs) -> np.ndarray:
        """The world's poses with the ego's replaced by the bicycle's; at anticipated arc lengths `s` the ego
        is anticipated straight on along its heading by the same distance (s[ego] - its arc length now)."""
        out = super().poses(t, s, *args, **kwargs)
        e = self.ego_state
        ahead = 0.0 if s is None else max(float(s[self.ego]) - float(self.s[self.ego]), 0.0)
        out[self.ego] = (e.x + ahead * math.cos(e.yaw), e.y + ahead * math.sin(e.yaw), e.yaw)
        return out

    def _vehicle_accel(self, i, t, pose, cen, cen_pre, pose_pre, speed) -> float:
        acc = super()._vehicle_accel(i, t, pose, cen, cen_pre, pose_pre, speed)
        if i == self.ego:
            self.ego_idm_accel = acc
        return acc

    def advance(self, ego_state: BicycleState) -> None:
        """One 10 Hz step of the traffic with the ego already moved to `ego_state`."""
        s_ego = float(self.s[self.ego])
        self.step(self.t)
        self.t += SIM_DT
        self.s[self.ego] = s_ego  # the world's step moved it on by IDM: the ego's arc length is its projection
        self.set_ego(ego_state)

    def set_ego(self, ego_state: BicycleState) -> None:
        self.ego_state = ego_state
        e = self.ego
        path = self.agents[e].path
        s_prev = float(self.s[e])
        s, lat, _ = path.project(np.array([[ego_state.x, ego_state.y]]), s_prev - 5.0, s_prev + 15.0)
        was_on = self.on_route
        self.on_route = bool(np.isfinite(s[0]) and abs(lat[0]) <= ROUTE_TOLERANCE)
        if np.isfinite(s[0]):  # beside the route too: the world places the ego where it really is
            self.s[e] = float(np.clip(s[0], 0.0, path.length))
        if self.on_route and was_on:  # progress stops while the ego is off its route
            self.progress += float(self.s[e]) - s_prev
        self.v[e] = ego_state.v

    def world_poses(self) -> np.ndarray:
        """(N, 3) reference poses now (ego: rear axle; others: box centre)."""
        return self.poses(self.t)
