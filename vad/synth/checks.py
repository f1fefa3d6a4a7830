"""Sanity checks of a simulated scene: footprint overlaps between agents, and the ego staying on the road.

The generator redraws a scene whose ego collides or leaves the drivable area, so that the expert it records
is a safe one; overlaps between other agents are counted and reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vad.synth.agents import Agent
from vad.synth.simulate import Trajectories


@dataclass(frozen=True)
class SceneCheck:
    ego_collisions: int  # steps at which the ego overlaps another agent
    ego_off_road: int  # steps at which the ego footprint leaves the drivable area
    agent_collisions: int  # (step, pair) overlaps of a vehicle with another agent, ego excluded

    @property
    def ok(self) -> bool:
        return self.ego_collisions == 0 and self.ego_off_road == 0


def footprint(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) [m] of a box centred at (x, y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2, width / 2
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals (4, 2)."""
    for poly in (a, b):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            n = np.array([-e[1], e[0]])
            pa, pb = a @ n, b @ n
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def check_scene(agents: list[Agent], traj: Trajectories, drivable, every: int = 1) -> SceneCheck:
    from shapely.geometry import Polygon
    from shapely.prepared import prep

    road = prep(drivable.buffer(0.05))
    centres = traj.pose[..., :2].copy()
    ego = next(i for i, a in enumerate(agents) if a.ego)
    h = traj.pose[:, ego, 2]
    centres[:, ego] += 1.3 * np.stack([np.cos(h), np.sin(h)], axis=-1)
    radius = np.array([math.hypot(a.size[0], a.size[1]) / 2 for a in agents])
    vehicle = np.array([a.kind == "vehicle" for a in agents])
    ego_hits = off = agent_hits = 0
    for k in range(0, len(traj.t), every):
        boxes: dict[int, np.ndarray] = {}

        def box(i: int, k: int = k, boxes: dict = boxes) -> np.ndarray:
            if i not in boxes:
                boxes[i] = footprint(*centres[k, i], traj.pose[k, i, 2], agents[i].size[0], agents[i].size[1])
            return boxes[i]

        if not road.contains(Polygon(box(ego))):
            off += 1
        d = np.linalg.norm(centres[k, :, None] - centres[k, None, :], axis=-1)
        close = np.argwhere(np.triu(d < radius[:, None] + radius[None, :], 1))
        hit_ego = False
        for i, j in close:
            if not (i == ego or j == ego or vehicle[i] or vehicle[j]):
                continue
            if _overlap(box(i), box(j)):
                if i == ego or j == ego:
                    hit_ego = True
                else:
                    agent_hits += 1
        ego_hits += hit_ego
    return SceneCheck(ego_hits, off, agent_hits)
