"""Vectorised separation of the ego box from agent boxes and map points, with the separating direction.

The backends' own geometry, vectorised for the per-scene preparation (the solver rounds run the same
arithmetic compiled, safety.linearize_kernels; the verifier uses its own, safety.check). For two oriented boxes the
separating-axis value max_a [|a.(c_E - c_O)| - h_E(a) - h_O(a)] over the four edge normals is the exact
negative penetration depth when they overlap and a lower bound of the distance when they do not, so a
constraint on it is never optimistic. h_X(a) = hl |a.u_X| + hw |a.n_X| is a box's half-extent along a.
"""

from __future__ import annotations

import numpy as np


def half_extent(axis: np.ndarray, yaw: np.ndarray, hl: np.ndarray, hw: np.ndarray) -> np.ndarray:
    """(...) support of boxes along unit `axis` (..., 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return hl * np.abs(axis[..., 0] * c + axis[..., 1] * s) + hw * np.abs(-axis[..., 0] * s + axis[..., 1] * c)


def box_separation(ce: np.ndarray, ye: np.ndarray, hle, hwe, co: np.ndarray, yo: np.ndarray, hlo, hwo
                   ) -> tuple[np.ndarray, np.ndarray]:
    """SAT value (...) [m] and the unit axis (..., 2) oriented from the other box towards the ego."""
    axes = np.stack([np.stack([np.cos(ye), np.sin(ye)], -1), np.stack([-np.sin(ye), np.cos(ye)], -1),
                     np.stack([np.cos(yo), np.sin(yo)], -1), np.stack([-np.sin(yo), np.cos(yo)], -1)], -2)
    d = (ce - co)[..., None, :]  # (..., 1, 2)
    proj = (axes * d).sum(-1)  # (..., 4)
    gap = np.abs(proj) - half_extent(axes, ye[..., None], hle[..., None] if np.ndim(hle) else hle,
                                     hwe[..., None] if np.ndim(hwe) else hwe) \
        - half_extent(axes, yo[..., None], np.asarray(hlo)[..., None], np.asarray(hwo)[..., None])
    k = np.argmax(gap, axis=-1)
    best = np.take_along_axis(gap, k[..., None], -1)[..., 0]
    axis = np.take_along_axis(axes, k[..., None, None].repeat(2, -1), -2)[..., 0, :]
    sign = np.where(np.take_along_axis(proj, k[..., None], -1)[..., 0] >= 0, 1.0, -1.0)
    return best, axis * sign[..., None]


def point_separation(ce: np.ndarray, ye: np.ndarray, hl: float, hw: float, q: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (...) [m] from the ego box to points q (..., 2), and the unit direction from the
    point towards the ego (moving the ego along it increases the distance)."""
    c, s = np.cos(ye), np.sin(ye)
    d = q - ce
    lx = c * d[..., 0] + s * d[..., 1]
    ly = -s * d[..., 0] + c * d[..., 1]
    dx, dy = np.abs(lx) - hl, np.abs(ly) - hw
    ox, oy = np.maximum(dx, 0.0), np.maximum(dy, 0.0)
    out = np.sqrt(ox * ox + oy * oy)  # (np.hypot is several times slower)
    inside = out <= 1e-12
    dist = np.where(inside, np.maximum(dx, dy), out)
    sx, sy = np.where(lx >= 0, 1.0, -1.0), np.where(ly >= 0, 1.0, -1.0)
    gx = np.where(inside, np.where(dx >= dy, sx, 0.0), sx * ox / np.maximum(out, 1e-12))
    gy = np.where(inside, np.where(dx >= dy, 0.0, sy), sy * oy / np.maximum(out, 1e-12))
    # local gradient of the distance w.r.t. q is (gx, gy); towards the ego = minus it, in the world frame
    wx, wy = c * gx - s * gy, s * gx + c * gy
    return dist, -np.stack([wx, wy], -1)
