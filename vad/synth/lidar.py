"""A small, schematic LIDAR_TOP sweep: rings on the ground plus points on the side faces of nearby boxes.

Not a lidar simulation (no occlusion, no beam model): it gives each keyframe a valid `.pcd.bin` (float32 x, y,
z, intensity, ring index per point, in the lidar frame) and each annotation a `num_lidar_pts`: the number of
written points the devkit's `points_in_box` finds in the box, positive for every box whose centre lies within
`LIDAR_RANGE` of the sensor (face points lie `_FACE_INSET` inside their box; no ground point lies under a box).
"""

from __future__ import annotations

import numpy as np

LIDAR_RANGE = 70.0  # [m]
_RINGS = (4.0, 6.0, 9.0, 13.0, 18.0, 25.0, 35.0, 50.0)  # [m] ground ring radii
_AZIMUTHS = 120
_FACE_GRID = (-0.4, 0.0, 0.4)  # fractions of the face half-extent sampled along and up each side face
_FACE_INSET = 0.02  # [m] face points this far inside the box (on the face, float32 rounding puts half outside)
_GROUND_CLEARANCE = 0.05  # [m] no ground point within this margin of a box footprint


def _in_footprint(points: np.ndarray, box: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """(N,) bool: the points (N, >= 2) [m] within the footprint of `box` (x, y, z, l, w, h, yaw), grown by
    `margin` [m] on every side."""
    x, y, _z, length, w, _h, yaw = box
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = points[:, 0] - x, points[:, 1] - y
    return (np.abs(c * dx + s * dy) <= length / 2 + margin) & (np.abs(-s * dx + c * dy) <= w / 2 + margin)


def lidar_sweep(world_to_lidar: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (M, 5) float32 in the lidar frame and per-box point counts (N,) for boxes (N, 7) world frame."""
    az = np.linspace(-np.pi, np.pi, _AZIMUTHS, endpoint=False)
    lidar_to_world = np.linalg.inv(world_to_lidar)
    origin = lidar_to_world[:3, 3]
    rings = []
    for k, r in enumerate(_RINGS):
        p = np.stack([origin[0] + r * np.cos(az), origin[1] + r * np.sin(az), np.zeros_like(az), np.full_like(az, k)], -1)
        rings.append(p)
    ground = np.concatenate(rings)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    for box in boxes:
        ground = ground[~_in_footprint(ground, box, _GROUND_CLEARANCE)]
    pts = [ground]
    g = np.array(_FACE_GRID)
    for x, y, z, length, w, h, yaw in boxes:
        if np.hypot(x - origin[0], y - origin[1]) > LIDAR_RANGE:
            continue
        u, v = np.meshgrid(g, g, indexing="ij")
        faces = []
        for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):  # front, back, left, right faces
            along = u.ravel() * (w if sx else length)
            lx = sx * (length / 2 - _FACE_INSET) + (0 if sx else along)
            ly = sy * (w / 2 - _FACE_INSET) + (0 if sy else along)
            faces.append(np.stack([np.broadcast_to(lx, along.shape), np.broadcast_to(ly, along.shape), v.ravel() * h], -1))
        local = np.concatenate(faces)
        c, s = np.cos(yaw), np.sin(yaw)
        wx = x + c * local[:, 0] - s * local[:, 1]
        wy = y + s * local[:, 0] + c * local[:, 1]
        wz = z + local[:, 2]
        pts.append(np.stack([wx, wy, wz, np.full_like(wx, -1.0)], -1))
    counts = np.zeros(len(boxes), dtype=np.int64)
    if len(pts) > 1:  # every box counts the face points inside it, its own and those of a box overlapping it
        face = np.concatenate(pts[1:])
        for i, box in enumerate(boxes):
            counts[i] = np.count_nonzero(_in_footprint(face, box) & (np.abs(face[:, 2] - box[2]) <= box[5] / 2))
    allp = np.concatenate(pts)
    ring = allp[:, 3].copy()
    hom = np.concatenate([allp[:, :3], np.ones((len(allp), 1))], 1) @ world_to_lidar.T
    intensity = np.where(ring < 0, 40.0, 5.0)
    out = np.stack([hom[:, 0], hom[:, 1], hom[:, 2], intensity, np.maximum(ring, 0.0)], -1)
    return out.astype(np.float32), counts
