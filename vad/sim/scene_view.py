"""What the planners and the filter see at a replanning step: the GT scene in the ego's current frame.

`SceneView` holds, in the ego frame at the replanning time (rear-axle origin, x forward, y left): agent
boxes with constant-velocity futures (the closed loop does not know the future; this is the prediction a
privileged planner would make), and the map's dividers and boundaries clipped to the perception range.
`filter_input` turns it and a plan into a `safety.FilterInput`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vad.conventions import DT, T_FUTURE, X_RANGE, Y_RANGE

DIVIDER, BOUNDARY = 0, 2  # vad.conventions.MapClass values (the filter's map labels)


@dataclass(frozen=True)
class SceneView:
    speed: float  # [m/s] ego
    accel: float  # [m/s^2] ego, longitudinal, over the last 10 Hz step
    yaw_rate: float  # [rad/s] ego
    boxes: np.ndarray  # (N, 5) x, y [m], l, w [m], yaw [rad] box centres, ego frame
    velocities: np.ndarray  # (N, 2) [m/s] ego frame
    futures: np.ndarray  # (N, T, 2) [m] box centres at t = 1..T (constant velocity)
    labels: tuple[str, ...]  # (N,) category names
    map_points: tuple[np.ndarray, ...]  # M polylines (P_i, 2) [m]
    map_labels: np.ndarray  # (M,) int64 0 divider / 2 boundary


def world_to_ego(xy: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - np.array([x, y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def ego_to_world(xy: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


def map_lines(tile) -> tuple[list[np.ndarray], list[int]]:
    """World polylines of a tile: road and lane dividers (label 0) and drivable-area outlines (label 2)."""
    from shapely.geometry import MultiPolygon

    lines, labels = [], []
    for pts, _ in tile.road_dividers + tile.lane_dividers:
        lines.append(np.asarray(pts, dtype=np.float64))
        labels.append(DIVIDER)
    area = tile.drivable()
    for poly in (area.geoms if isinstance(area, MultiPolygon) else [area]):
        for ring in [poly.exterior, *poly.interiors]:
            lines.append(np.asarray(ring.coords, dtype=np.float64))
            labels.append(BOUNDARY)
    return lines, labels


def clip_lines(lines, labels, x, y, yaw) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Polylines in the ego frame, cut to the perception range (pieces of >= 2 points)."""
    import shapely
    from shapely.geometry import LineString, box

    window = box(X_RANGE[0], Y_RANGE[0], X_RANGE[1], Y_RANGE[1])
    out, out_labels = [], []
    for pts, lab in zip(lines, labels, strict=True):
        local = world_to_ego(pts, x, y, yaw)
        if len(local) < 2:
            continue
        if np.all(np.abs(local[:, 0]) > 80.0) or np.all(np.abs(local[:, 1]) > 80.0):
            continue
        piece = LineString(local).intersection(window)
        for part in shapely.get_parts(piece):
            if part.geom_type == "LineString" and len(part.coords) >= 2 and part.length > 0.5:
                out.append(np.asarray(part.coords, dtype=np.float64))
                out_labels.append(lab)
    return tuple(out), np.asarray(out_labels, dtype=np.int64)


def scene_view(traffic, lines, labels, accel: float, yaw_rate: float, steps: int = T_FUTURE, dt: float = DT
               ) -> SceneView:
    """The view from the ego of a `vad.sim.traffic.ReactiveTraffic` now."""
    e = traffic.ego_state
    poses = traffic.world_poses()
    keep = []
    for i in range(len(traffic.agents)):
        if i == traffic.ego:
            continue
        rel = world_to_ego(poses[i, :2], e.x, e.y, e.yaw)[0]
        if X_RANGE[0] <= rel[0] <= X_RANGE[1] and Y_RANGE[0] <= rel[1] <= Y_RANGE[1]:
            keep.append(i)
    n = len(keep)
    boxes = np.zeros((n, 5))
    vel = np.zeros((n, 2))
    for k, i in enumerate(keep):
        a = traffic.agents[i]
        c = world_to_ego(poses[i, :2], e.x, e.y, e.yaw)[0]
        yaw = float(poses[i, 2] - e.yaw)
        boxes[k] = (c[0], c[1], a.size[0], a.size[1], math.atan2(math.sin(yaw), math.cos(yaw)))
        vel[k] = float(traffic.v[i]) * np.array([math.cos(yaw), math.sin(yaw)]) if a.kind != "static" else 0.0
    t = dt * np.arange(1, steps + 1)
    futures = boxes[:, None, :2] + t[None, :, None] * vel[:, None, :]
    pts, labs = clip_lines(lines, labels, e.x, e.y, e.yaw)
    names = tuple(traffic.agents[i].category for i in keep)
    return SceneView(e.v, accel, yaw_rate, boxes, vel, futures, names, pts, labs)


def filter_input(view: SceneView, plan: np.ndarray, dt: float = DT, token: str = ""):
    from safety import EgoState, FilterInput

    n = len(view.boxes)
    return FilterInput(
        plan=np.asarray(plan, dtype=np.float64), ego=EgoState(speed=view.speed, accel=view.accel,
                                                             yaw_rate=view.yaw_rate),
        dt=dt, token=token, agent_boxes=view.boxes, agent_scores=np.ones(n), agent_labels=view.labels,
        mode_trajs=view.futures[:, None], mode_probs=np.ones((n, 1)), mode_mask=np.ones((n, 1), bool),
        map_points=view.map_points, map_labels=view.map_labels, map_scores=np.ones(len(view.map_labels)),
    )
