"""Collision by the ST-P3 / VAD occupancy method: GT agents rasterised on a 0.5 m grid, ego box cells tested.

At every future step t the GT agents of the current keyframe, moved along their GT futures (only those
annotated at t and of the configured classes), are rasterised into a BEV grid of `resolution` cells covering
[-half_extent, half_extent]^2 around the t0 ego; a cell is occupied when its centre lies inside a box. The
ego footprint at waypoint t is rasterised the same way, and the step collides when any ego cell is occupied.
As in the reference, a step where the GT ego trajectory itself collides does not count as a collision of
the plan (`stp3_collisions`), and the ego box is not rotated with the heading unless `rotate_ego`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eval.metrics.plan_geometry import agent_boxes_along_future, box_corners, ego_boxes


@dataclass(frozen=True)
class Grid:
    resolution: float = 0.5  # [m] cell size
    half_extent: float = 50.0  # [m]

    @property
    def size(self) -> int:
        return int(round(2 * self.half_extent / self.resolution))

    def centres(self, idx: np.ndarray) -> np.ndarray:
        """[m] centre coordinate of cell indices (same along x and y)."""
        return -self.half_extent + self.resolution * (np.asarray(idx) + 0.5)


def box_cells(box: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Indices (ix, iy) of the grid cells whose centres lie inside one box (5,) (x -> ix, y -> iy)."""
    corners = box_corners(box)
    lo = np.floor((corners.min(axis=0) + grid.half_extent) / grid.resolution).astype(int)
    hi = np.ceil((corners.max(axis=0) + grid.half_extent) / grid.resolution).astype(int)
    lo, hi = np.clip(lo, 0, grid.size), np.clip(hi, 0, grid.size)
    if np.any(hi <= lo):
        return np.zeros(0, int), np.zeros(0, int)
    ix, iy = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
    dx, dy = grid.centres(ix) - box[0], grid.centres(iy) - box[1]
    c, s = np.cos(box[4]), np.sin(box[4])
    inside = (np.abs(c * dx + s * dy) <= box[2] / 2 + 1e-9) & (np.abs(-s * dx + c * dy) <= box[3] / 2 + 1e-9)
    return ix[inside], iy[inside]


def rasterise(boxes: np.ndarray, grid: Grid) -> np.ndarray:
    """(size, size) bool occupancy of boxes (K, 5), indexed [ix, iy]."""
    occ = np.zeros((grid.size, grid.size), dtype=bool)
    for b in np.asarray(boxes, dtype=np.float64).reshape(-1, 5):
        ix, iy = box_cells(b, grid)
        occ[ix, iy] = True
    return occ


def agent_occupancy(
    boxes: np.ndarray,
    labels: np.ndarray,
    agent_future: np.ndarray,
    agent_future_mask: np.ndarray,
    class_ids: tuple[int, ...],
    grid: Grid,
    static_motion: float = 0.2,
) -> np.ndarray:
    """(T, size, size) bool: the GT agents of `class_ids` at every future step."""
    keep = np.isin(np.asarray(labels), class_ids)
    future = np.asarray(agent_future, dtype=np.float64)
    t = future.shape[1]
    moved, valid = agent_boxes_along_future(
        boxes[keep], future[keep], np.asarray(agent_future_mask)[keep], static_motion
    )
    return (
        np.stack([rasterise(moved[valid[:, i], i], grid) for i in range(t)])
        if t
        else np.zeros((0,) + (grid.size,) * 2, bool)
    )


def ego_hits(plan: np.ndarray, occupancy: np.ndarray, grid: Grid, rotate_ego: bool) -> np.ndarray:
    """(T,) bool: the ego footprint at waypoint t (cells inside the grid) touches an occupied cell at t."""
    hits = np.zeros(len(plan), dtype=bool)
    for t, b in enumerate(ego_boxes(plan, rotate=rotate_ego)):
        ix, iy = box_cells(b, grid)
        hits[t] = bool(occupancy[t, ix, iy].any())
    return hits


def stp3_collisions(
    plan: np.ndarray,
    gt_plan: np.ndarray,
    occupancy: np.ndarray,
    grid: Grid,
    rotate_ego: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step collision flags as ST-P3 / VAD count them.

    plan, gt_plan: (T, 2) [m]; occupancy (T, size, size) from `agent_occupancy`.
    Returns (plan collides and the GT does not, GT collides), both (T,) bool.
    """
    gt = ego_hits(gt_plan, occupancy, grid, rotate_ego)
    return ego_hits(plan, occupancy, grid, rotate_ego) & ~gt, gt
