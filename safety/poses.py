"""Poses along a plan: headings from the direction of motion, speeds, and the sub-step poses between steps.

Convention (shared by the verifier and both backends): waypoint t is the rear axle at time t*dt; the
heading of pose t is the direction of the segment p_{t-1} -> p_t (p_0 = origin, heading 0 at t0), held from
the previous pose where the segment is shorter than `STATIONARY` (the car is stopped); the speed of pose t
is |p_t - p_{t-1}| / dt. Between waypoints the rear axle moves on the segment with the heading of pose t.
"""

from __future__ import annotations

import numpy as np
from numba import njit

STATIONARY = 0.05  # [m] per step: shorter segments keep the previous heading


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """To (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, np.float64), 2 * np.pi)


@njit(cache=True)
def _headings_kernel(plan, yaw0, stationary):  # pragma: no cover (compiled)
    T = plan.shape[0]
    yaw = np.empty(T)
    prev, px, py = yaw0, 0.0, 0.0
    for t in range(T):
        dx, dy = plan[t, 0] - px, plan[t, 1] - py
        if np.sqrt(dx * dx + dy * dy) >= stationary:
            prev = np.arctan2(dy, dx)
        yaw[t] = prev
        px, py = plan[t, 0], plan[t, 1]
    return yaw


def headings(plan: np.ndarray, yaw0: float = 0.0) -> np.ndarray:
    """(T,) [rad] heading of each pose (direction of motion, held while stopped); one compiled pass."""
    return _headings_kernel(np.ascontiguousarray(plan, np.float64).reshape(-1, 2), float(yaw0), STATIONARY)


@njit(cache=True)
def _trajectory_kernel(plan, stationary):  # pragma: no cover (compiled)
    """(T, 4): the positions, `_headings_kernel`'s headings and the segment lengths (numpy's norm of two:
    sqrt(dx^2 + dy^2)); the caller divides the last column by dt."""
    T = plan.shape[0]
    out = np.empty((T, 4))
    yaw = _headings_kernel(plan, 0.0, stationary)
    px, py = 0.0, 0.0
    for t in range(T):
        dx, dy = plan[t, 0] - px, plan[t, 1] - py
        out[t, 0], out[t, 1], out[t, 2], out[t, 3] = plan[t, 0], plan[t, 1], yaw[t], np.sqrt(dx * dx + dy * dy)
        px, py = plan[t, 0], plan[t, 1]
    return out


def trajectory(plan: np.ndarray, dt: float) -> np.ndarray:
    """(T, 4) x [m], y [m], yaw [rad], speed [m/s] of a plan, exactly its own positions (one compiled pass;
    the division by dt in numpy, so that a zero dt gives infinite speeds rather than an error)."""
    plan = np.asarray(plan, np.float64)
    out = _trajectory_kernel(np.ascontiguousarray(plan).reshape(-1, 2), STATIONARY)
    out[:, 3] /= dt
    return out


@njit(cache=True)
def _substep_kernel(plan, yaw, substeps):  # pragma: no cover (compiled)
    """numpy's arithmetic: alpha = k / S, pos = prev + alpha * (p - prev), time = t + alpha."""
    T = plan.shape[0]
    pos = np.empty((T, substeps, 2))
    yaws = np.empty((T, substeps))
    times = np.empty((T, substeps))
    px, py = 0.0, 0.0
    for t in range(T):
        dx, dy = plan[t, 0] - px, plan[t, 1] - py
        for k in range(substeps):
            alpha = (k + 1) / substeps
            pos[t, k, 0] = px + alpha * dx
            pos[t, k, 1] = py + alpha * dy
            yaws[t, k] = yaw[t]
            times[t, k] = t + alpha
        px, py = plan[t, 0], plan[t, 1]
    return pos, yaws, times


def substep_poses(plan: np.ndarray, yaw: np.ndarray, substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses at fractions (1..S)/S of every interval (one compiled pass).

    Returns positions (T, S, 2) [m], headings (T, S) [rad] (pose t's), times (T, S) [steps since t0].
    """
    plan = np.ascontiguousarray(plan, np.float64).reshape(-1, 2)
    yaw = np.ascontiguousarray(yaw, np.float64).reshape(-1)
    if len(yaw) != len(plan):  # the compiled loop does not check its indices
        raise ValueError(f"substep_poses: {len(yaw)} headings for {len(plan)} waypoints")
    return _substep_kernel(plan, yaw, int(substeps))


def box_corners(center: np.ndarray, yaw: np.ndarray, length: np.ndarray | float, width: np.ndarray | float
                ) -> np.ndarray:
    """(..., 4, 2) [m] corners of oriented boxes, counter-clockwise from front-left (length, width: per box
    or one for all)."""
    center = np.asarray(center, np.float64)
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    hl, hw = np.asarray(length) / 2.0, np.asarray(width) / 2.0
    lx, ly = np.stack([hl, -hl, -hl, hl], -1), np.stack([hw, hw, -hw, -hw], -1)  # (..., 4) in the box's axes
    return np.stack([c * lx - s * ly, s * lx + c * ly], -1) + center[..., None, :]


@njit(cache=True)
def _footprint_kernel(pos, cos, sin, r, hl, hw):  # pragma: no cover (compiled)
    P = pos.shape[0]
    centers = np.empty((P, 2))
    corners = np.empty((P, 4, 2))
    bbox = np.array([np.inf, np.inf, -np.inf, -np.inf])
    lx = (hl, -hl, -hl, hl)
    ly = (hw, hw, -hw, -hw)
    for p in range(P):
        c, s = cos[p], sin[p]
        cx, cy = pos[p, 0] + r * c, pos[p, 1] + r * s
        centers[p, 0], centers[p, 1] = cx, cy
        for k in range(4):
            x, y = c * lx[k] - s * ly[k] + cx, s * lx[k] + c * ly[k] + cy
            corners[p, k, 0], corners[p, k, 1] = x, y
            bbox[0], bbox[1] = min(bbox[0], x), min(bbox[1], y)
            bbox[2], bbox[3] = max(bbox[2], x), max(bbox[3], y)
    return centers, corners, bbox


def footprints(pos: np.ndarray, yaw: np.ndarray, rear_axle_to_center: float, length: float, width: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ego footprint at P rear-axle poses pos (P, 2) [m], yaw (P,) [rad]: box centres (P, 2), corners
    (P, 4, 2) as `box_corners`, and their joint bounding box (xmin, ymin, xmax, ymax) [m]; one compiled pass
    (the same arithmetic as `box_corners`)."""
    yaw = np.asarray(yaw, np.float64)
    return _footprint_kernel(np.ascontiguousarray(pos, np.float64), np.cos(yaw), np.sin(yaw),
                             float(rear_axle_to_center), np.asarray(length) / 2.0, np.asarray(width) / 2.0)
