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


def cells_in_boxes(boxes: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cells whose centres lie inside boxes (K, 5): (box index, ix, iy), x -> ix, y -> iy.

    Vectorised over the boxes: each box is tested on a common window of cells around its bounding box.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 5)
    empty = (np.zeros(0, int),) * 3
    if len(boxes) == 0:
        return empty
    corners = box_corners(boxes)  # (K, 4, 2)
    lo = np.floor((corners.min(axis=1) + grid.half_extent) / grid.resolution).astype(int)
    hi = np.ceil((corners.max(axis=1) + grid.half_extent) / grid.resolution).astype(int)
    lo, hi = np.clip(lo, 0, grid.size), np.clip(hi, 0, grid.size)
    span = int((hi - lo).max())
    if span <= 0:
        return empty
    off = np.arange(span)
    ix = lo[:, 0, None, None] + off[None, :, None]  # (K, S, 1)
    iy = lo[:, 1, None, None] + off[None, None, :]  # (K, 1, S)
    dx = grid.centres(ix) - boxes[:, 0, None, None]
    dy = grid.centres(iy) - boxes[:, 1, None, None]
    c, s = np.cos(boxes[:, 4])[:, None, None], np.sin(boxes[:, 4])[:, None, None]
    inside = (
        (ix < hi[:, 0, None, None])
        & (iy < hi[:, 1, None, None])
        & (np.abs(c * dx + s * dy) <= boxes[:, 2, None, None] / 2 + 1e-9)
        & (np.abs(-s * dx + c * dy) <= boxes[:, 3, None, None] / 2 + 1e-9)
    )
    k, a, b = np.nonzero(inside)
    return k, ix[k, a, 0], iy[k, 0, b]


def rasterise(boxes: np.ndarray, grid: Grid) -> np.ndarray:
    """(size, size) bool occupancy of boxes (K, 5), indexed [ix, iy]."""
    occ = np.zeros((grid.size, grid.size), dtype=bool)
    _, ix, iy = cells_in_boxes(boxes, grid)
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
    t, ix, iy = cells_in_boxes(ego_boxes(plan, rotate=rotate_ego), grid)
    hits = np.zeros(len(plan), dtype=bool)
    hits[t[occupancy[t, ix, iy]]] = True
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
