"""Pinhole projection from the ego frame into camera images, and 3D box corners (numpy).

`ego_to_image` builds the (4, 4) homogeneous matrix K @ inverse(cam_to_ego) that `Inputs.ego_to_img`
carries; `project` applies it. Box corners follow the devkit's order (`nuscenes.utils.data_classes.Box.corners`:
front four first, then back four), so corner-by-corner comparisons with the devkit are direct.
"""

from __future__ import annotations

import numpy as np

from vad.conventions import Box

MIN_DEPTH = 0.1  # [m] points closer to (or behind) the image plane are not visible


def ego_to_image(intrinsics: np.ndarray, cam_to_ego: np.ndarray) -> np.ndarray:
    """(..., 4, 4) ego frame -> homogeneous pixels (u*d, v*d, d, 1) from K (..., 3, 3) [px] and cam_to_ego (..., 4, 4)."""
    intrinsics = np.asarray(intrinsics, dtype=np.float64)
    cam_to_ego = np.asarray(cam_to_ego, dtype=np.float64)
    k4 = np.broadcast_to(np.eye(4), intrinsics.shape[:-2] + (4, 4)).copy()
    k4[..., :3, :3] = intrinsics
    return k4 @ np.linalg.inv(cam_to_ego)  # a general inverse: stored calibrations are not exactly rigid


def project(ego_to_img: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (..., P, 2) [px] and depths (..., P) [m] of ego-frame points (P, 3) through (..., 4, 4) matrices."""
    points = np.asarray(points, dtype=np.float64)
    homo = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)  # (P, 4)
    cam = homo @ np.swapaxes(np.asarray(ego_to_img), -1, -2)  # (..., P, 4)
    depth = cam[..., 2]
    uv = cam[..., :2] / np.where(np.abs(depth) < 1e-9, 1e-9, depth)[..., None]
    return uv, depth


def scale_intrinsics(intrinsics: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """K (..., 3, 3) of an image resized by (sx, sy) = (new W / old W, new H / old H)."""
    k = np.array(intrinsics, dtype=np.float64, copy=True)
    k[..., 0, :] *= sx
    k[..., 1, :] *= sy
    return k


def box_corners(boxes: np.ndarray) -> np.ndarray:
    """(A, 8, 3) [m] corners of boxes (A, 9) (vad.conventions.Box), in the boxes' frame."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, boxes.shape[-1] if np.ndim(boxes) else 9)
    length, w, h = boxes[:, Box.L, None], boxes[:, Box.W, None], boxes[:, Box.H, None]
    x = length / 2 * np.array([1, 1, 1, 1, -1, -1, -1, -1])
    y = w / 2 * np.array([1, -1, -1, 1, 1, -1, -1, 1])
    z = h / 2 * np.array([1, 1, -1, -1, 1, 1, -1, -1])
    c, s = np.cos(boxes[:, Box.YAW, None]), np.sin(boxes[:, Box.YAW, None])
    out = np.stack([c * x - s * y, s * x + c * y, z], axis=-1)  # (A, 8, 3)
    return out + boxes[:, None, [Box.X, Box.Y, Box.Z]]
