"""Lane-direction violation: the plan's heading against the direction of the nearest GT lane divider.

At each waypoint, among the GT dividers within `divider_radius` of the heading-aware ego footprint, the one
nearest to the footprint gives the lane direction: that of its segment nearest to the footprint centre.
The step violates when the plan heading differs from it by more than `max_heading_error`, modulo pi
(divider polylines carry no driving direction). Steps with no divider in reach do not violate. This is the
filter's direction constraint (safety config: divider_radius, max_heading_error) used as a metric.
"""

from __future__ import annotations

import math

import numpy as np

from eval.metrics.plan_geometry import box_corners, ego_boxes
from vad.conventions import MapClass


def _nearest_segment_direction(line: np.ndarray, point: np.ndarray) -> float:
    """[rad] direction of the segment of `line` (P, 2) nearest to `point` (2,)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    denom = np.maximum((ab**2).sum(axis=1), 1e-12)
    u = np.clip(((point - a) * ab).sum(axis=1) / denom, 0.0, 1.0)
    d = np.linalg.norm(a + u[:, None] * ab - point, axis=1)
    d[(ab**2).sum(axis=1) < 1e-12] = np.inf  # zero-length segments have no direction
    seg = ab[int(np.argmin(d))]
    return math.atan2(seg[1], seg[0])


def direction_violations(
    plan: np.ndarray,
    map_points: np.ndarray,
    map_labels: np.ndarray,
    divider_radius: float = 2.0,
    max_heading_error: float = math.radians(30.0),
) -> np.ndarray:
    """(T,) bool. plan (T, 2) [m]; map_points (M, P, 2) [m]; map_labels (M,)."""
    import shapely

    plan = np.asarray(plan, dtype=np.float64)
    pts = np.asarray(map_points, dtype=np.float64)
    dividers = pts[np.asarray(map_labels) == MapClass.DIVIDER] if len(pts) else pts
    out = np.zeros(len(plan), dtype=bool)
    if len(dividers) == 0:
        return out
    boxes = ego_boxes(plan, rotate=True)
    footprints = shapely.polygons(box_corners(boxes))
    dist = shapely.distance(footprints[:, None], shapely.linestrings(dividers)[None, :])  # (T, D) [m]
    for t in range(len(plan)):
        j = int(np.argmin(dist[t]))
        if dist[t, j] > divider_radius:
            continue
        lane = _nearest_segment_direction(dividers[j], boxes[t, :2])
        err = abs((boxes[t, 4] - lane + math.pi / 2) % math.pi - math.pi / 2)  # [rad] in [0, pi/2]
        out[t] = err > max_heading_error
    return out
