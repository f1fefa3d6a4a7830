"""Per-step infraction checks of the closed loop: collisions (exact boxes), off-road, red-line crossings.

- collision: the ego footprint (vad.conventions' box, its centre 1.3 m ahead of the rear axle) overlaps an
  agent's oriented box (shapely polygons; exact); one event per agent and contact (a new contact after
  separating counts again), classed pedestrian / vehicle / static layout by the agent's category;
- off-road: more than `OFFROAD_TOLERANCE` m^2 of the footprint lies outside the tile's drivable area;
- red line: the footprint touches a road divider (the yellow line between the two directions), one event
  per onset. The junction has no road divider, so turning across it is not an infraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vad.conventions import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH

OFFROAD_TOLERANCE = 0.1  # [m^2]


def box_polygon(x: float, y: float, yaw: float, length: float, width: float):
    from shapely.geometry import Polygon

    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2, width / 2
    pts = [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]
    return Polygon(pts)


def collision_class(category: str) -> str:
    if category.startswith("human."):
        return "pedestrian"
    if category.startswith("vehicle."):
        return "vehicle"
    return "static"


@dataclass
class InfractionLog:
    collisions: list[dict] = field(default_factory=list)  # {"t", "agent", "class", "category"}
    red_lines: list[float] = field(default_factory=list)  # [s] onset times
    offroad_steps: int = 0
    offroad_distance: float = 0.0  # [m] driven while off-road
    distance: float = 0.0  # [m] driven in all
    steps: int = 0
    _touching: set = field(default_factory=set)
    _on_red: bool = False


class InfractionChecker:
    def __init__(self, tile):
        import shapely
        from shapely.geometry import LineString

        self.drivable = tile.drivable()
        shapely.prepare(self.drivable)
        self.dividers = [LineString(np.asarray(p)) for p, _ in tile.road_dividers if len(p) >= 2]
        self.log = InfractionLog()

    def ego_footprint(self, x: float, y: float, yaw: float):
        cx = x + EGO_REAR_AXLE_TO_CENTER * math.cos(yaw)
        cy = y + EGO_REAR_AXLE_TO_CENTER * math.sin(yaw)
        return box_polygon(cx, cy, yaw, EGO_LENGTH, EGO_WIDTH)

    def check(self, t: float, traffic, moved: float) -> None:
        """Check the state of a `ReactiveTraffic` after a step in which the ego moved `moved` metres."""
        log = self.log
        log.steps += 1
        log.distance += moved
        e = traffic.ego_state
        foot = self.ego_footprint(e.x, e.y, e.yaw)
        poses = traffic.world_poses()
        touching = set()
        for i, a in enumerate(traffic.agents):
            if i == traffic.ego:
                continue
            px, py, pyaw = poses[i]
            if abs(px - e.x) > 15.0 or abs(py - e.y) > 15.0:
                continue
            if foot.intersects(box_polygon(px, py, pyaw, a.size[0], a.size[1])):
                touching.add(i)
                if i not in log._touching:
                    log.collisions.append({"t": round(t, 2), "agent": i, "class": collision_class(a.category),
                                           "category": a.category})
        log._touching = touching
        outside = foot.difference(self.drivable).area
        if outside > OFFROAD_TOLERANCE:
            log.offroad_steps += 1
            log.offroad_distance += moved
        on_red = any(foot.intersects(d) for d in self.dividers)
        if on_red and not log._on_red:
            log.red_lines.append(round(t, 2))
        log._on_red = on_red
