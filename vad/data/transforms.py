"""Rigid transforms as 4x4 homogeneous matrices: built from nuScenes poses, applied to points and yaws."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pyquaternion import Quaternion


def pose_matrix(translation: Sequence[float], rotation_wxyz: Sequence[float]) -> np.ndarray:
    """(4, 4) child frame -> parent frame from a nuScenes `translation` [m] and `rotation` (w, x, y, z)."""
    m = np.eye(4)
    m[:3, :3] = Quaternion(list(rotation_wxyz)).rotation_matrix
    m[:3, 3] = np.asarray(translation, dtype=np.float64)
    return m


def invert(m: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    out = np.eye(4)
    r = m[:3, :3]
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ m[:3, 3]
    return out


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform (..., 3) points [m] by the (4, 4) matrix `m`."""
    points = np.asarray(points, dtype=np.float64)
    return points @ m[:3, :3].T + m[:3, 3]


def apply_2d(m: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """Transform (..., 2) ground-plane points [m] (z = 0) by `m`, keeping x, y."""
    points_xy = np.asarray(points_xy, dtype=np.float64)
    return points_xy @ m[:2, :2].T + m[:2, 3]


def yaw_of(m: np.ndarray) -> float:
    """Heading [rad] in (-pi, pi] of the x axis of the rotation in `m`, seen in the parent frame's xy plane."""
    return wrap_angle(float(np.arctan2(m[1, 0], m[0, 0])))


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles [rad] into (-pi, pi]."""
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=np.float64), 2.0 * np.pi)
    return float(w) if np.ndim(w) == 0 else w
