"""The filter's view of a highway-env scene: vehicles as boxes with constant-velocity futures, and the
road's outer edges (boundaries) and lane lines (dividers) on straight highway lanes, in the ego frame.

The intersection's map is left out (its lanes are arcs crossing each other; no boundary polylines are
drawn from it): there the filter enforces the agent constraint and kinematics only.
"""

from __future__ import annotations

import math

import numpy as np

from vad.conventions import DT, T_FUTURE, X_RANGE, Y_RANGE
from vad.sim.scene_view import world_to_ego

BOUNDARY, DIVIDER = 2, 0


def _lane_lines(env, ego) -> tuple[list[np.ndarray], list[int]]:
    from highway_env.road.lane import StraightLane

    net = env.unwrapped.road.network
    lines, labels = [], []
    ex, ey = float(ego.position[0]), float(ego.position[1])
    for tos in net.graph.values():
        for lanes in tos.values():
            if not all(isinstance(lane, StraightLane) for lane in lanes):
                return [], []  # not a plain highway: no map for the filter
            for k, lane in enumerate(lanes):
                s0, _ = lane.local_coordinates(np.array([ex, ey]))
                ss = np.linspace(max(s0 - 40.0, 0.0), min(s0 + 70.0, lane.length), 45)
                for side in (-1, 1):
                    pts = np.array([lane.position(s, side * lane.width_at(s) / 2) for s in ss])
                    outer = (side == -1 and k == 0) or (side == 1 and k == len(lanes) - 1)
                    if outer or side == 1:
                        lines.append(pts)
                        labels.append(BOUNDARY if outer else DIVIDER)
    return lines, labels


def ego_motion(ego) -> tuple[float, float]:
    """The ego's acceleration [m/s^2] and yaw rate [rad/s] as highway-env integrates them: its last action's
    acceleration, and speed * sin(beta) / (length / 2) with the slip angle beta = atan(tan(steering) / 2)
    (`Vehicle.step`). The filter's kinematic limits (the jerk from the current acceleration) start there."""
    action = getattr(ego, "action", None) or {}
    accel = float(action.get("acceleration", 0.0))
    beta = math.atan(0.5 * math.tan(float(action.get("steering", 0.0))))
    return accel, float(ego.speed) * math.sin(beta) / (0.5 * float(ego.LENGTH))


def filter_input(env, plan: np.ndarray, dt: float = DT, steps: int = T_FUTURE, with_map: bool = True):
    from safety import EgoState, FilterInput

    u = env.unwrapped
    ego = u.vehicle
    ex, ey, eh = float(ego.position[0]), float(ego.position[1]), float(ego.heading)
    boxes, futs = [], []
    t = dt * np.arange(1, steps + 1)
    for v in u.road.vehicles:
        if v is ego:
            continue
        c = world_to_ego(np.asarray(v.position), ex, ey, eh)[0]
        if not (X_RANGE[0] <= c[0] <= X_RANGE[1] and Y_RANGE[0] <= c[1] <= Y_RANGE[1]):
            continue
        yaw = math.atan2(math.sin(v.heading - eh), math.cos(v.heading - eh))
        vel = float(v.speed) * np.array([math.cos(yaw), math.sin(yaw)])
        boxes.append([c[0], c[1], v.LENGTH, v.WIDTH, yaw])
        futs.append(c[None] + t[:, None] * vel[None])
    n = len(boxes)
    accel, yaw_rate = ego_motion(ego)
    lines, labels = _lane_lines(env, ego) if with_map else ([], [])
    local = tuple(world_to_ego(p, ex, ey, eh) for p in lines)
    return FilterInput(
        plan=np.asarray(plan, dtype=np.float64),
        ego=EgoState(speed=float(ego.speed), accel=accel, yaw_rate=yaw_rate, length=float(ego.LENGTH),
                     width=float(ego.WIDTH), rear_axle_to_center=0.0),
        dt=dt, agent_boxes=np.asarray(boxes, dtype=np.float64).reshape(n, 5), agent_scores=np.ones(n),
        agent_labels=("car",) * n, mode_trajs=np.asarray(futs, dtype=np.float64).reshape(n, 1, steps, 2),
        mode_probs=np.ones((n, 1)), mode_mask=np.ones((n, 1), bool), map_points=local,
        map_labels=np.asarray(labels, dtype=np.int64), map_scores=np.ones(len(labels)),
    )
