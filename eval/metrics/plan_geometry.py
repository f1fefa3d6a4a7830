"""Oriented boxes over the horizon: the ego footprint along a plan, and GT agents along their GT futures.

A box is (cx, cy, length, width, yaw) in the t0 ego frame [m, m, m, m, rad], length along the yaw.
Plan headings are the filter's (safety.poses.headings): the heading of waypoint t is the direction of
p_{t-1} -> p_t with p_0 the origin, held from the previous waypoint (0 at t0) while the segment is shorter
than 5 cm. The ego box centre lies `rear_axle_to_center` ahead of the rear axle along the heading.
"""

from __future__ import annotations

import numpy as np

from vad.conventions import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH, Box


def _held_heading(steps: np.ndarray, min_step: float, start: np.ndarray) -> np.ndarray:
    """(..., T) direction of each step (..., T, 2), held from the previous one (start (...,)) when short."""
    raw = np.arctan2(steps[..., 1], steps[..., 0])
    moving = np.linalg.norm(steps, axis=-1) >= min_step
    out = np.empty(raw.shape)
    prev = np.asarray(start, dtype=np.float64)
    for t in range(raw.shape[-1]):
        prev = np.where(moving[..., t], raw[..., t], prev)
        out[..., t] = prev
    return out


def plan_headings(plan: np.ndarray) -> np.ndarray:
    """(T,) [rad] heading of each waypoint of a plan (T, 2), as the filter and its verifier see it."""
    from safety.poses import headings

    return headings(np.asarray(plan, dtype=np.float64))


def ego_boxes(
    plan: np.ndarray,
    rotate: bool = True,
    length: float = EGO_LENGTH,
    width: float = EGO_WIDTH,
    rear_axle_to_center: float = EGO_REAR_AXLE_TO_CENTER,
) -> np.ndarray:
    """(T, 5) ego footprints along a plan (T, 2).

    rotate=False reproduces the ST-P3 / VAD occupancy metric: the box keeps the t0 axes (yaw 0) and its
    centre offset points along t0's +x whatever the plan's heading.
    """
    plan = np.asarray(plan, dtype=np.float64)
    yaw = plan_headings(plan) if rotate else np.zeros(len(plan))
    centre = plan + rear_axle_to_center * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    size = np.broadcast_to([length, width], (len(plan), 2))
    return np.column_stack([centre, size, yaw])


def agent_boxes_along_future(
    boxes: np.ndarray, future: np.ndarray, future_mask: np.ndarray, static_motion: float = 0.2
) -> tuple[np.ndarray, np.ndarray]:
    """GT agents moved along their GT futures.

    boxes (A, 9) vad.conventions.Box at t0; future (A, T, 2) [m] box centres at t = 1..T; future_mask (A, T).
    Returns boxes (A, T, 5) and valid (A, T). The yaw at t is the direction of motion from the previous
    position (t0's centre for t = 1), held from t0's box yaw while the agent moves less than
    `static_motion` per step (the records hold no future yaw).
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, len(Box))
    future = np.asarray(future, dtype=np.float64)
    a, t = future.shape[:2]
    mask = np.asarray(future_mask, dtype=bool).reshape(a, t)
    path = np.concatenate([boxes[:, None, [Box.X, Box.Y]], future], axis=1)  # (A, T+1, 2)
    steps = np.diff(path, axis=1)
    step_ok = mask & np.concatenate([np.ones((a, 1), bool), mask[:, :-1]], axis=1)  # both ends annotated
    steps = np.where(step_ok[..., None], steps, 0.0)
    yaw = _held_heading(steps, static_motion, boxes[:, Box.YAW])
    size = np.broadcast_to(boxes[:, None, [Box.L, Box.W]], (a, t, 2))
    return np.concatenate([future, size, yaw[..., None]], axis=-1), mask


def box_corners(box: np.ndarray) -> np.ndarray:
    """(..., 4, 2) corners of boxes (..., 5): front-left, rear-left, rear-right, front-right (counter-clockwise)."""
    box = np.asarray(box, dtype=np.float64)
    c, s = np.cos(box[..., 4]), np.sin(box[..., 4])
    hl, hw = box[..., 2] / 2, box[..., 3] / 2
    sx = np.array([1.0, -1.0, -1.0, 1.0])
    sy = np.array([1.0, 1.0, -1.0, -1.0])
    dx = sx * hl[..., None]
    dy = sy * hw[..., None]
    x = box[..., 0, None] + c[..., None] * dx - s[..., None] * dy
    y = box[..., 1, None] + s[..., None] * dx + c[..., None] * dy
    return np.stack([x, y], axis=-1)
