"""Boundary intersection: the ego footprint along a plan crosses a GT road-boundary polyline.

As "Is Ego Status All You Need for Open-Loop End-to-End Autonomous Driving?" (Li et al., CVPR 2024)
reports it: at each waypoint the heading-aware ego box (eval.metrics.plan_geometry) is tested against the
GT boundary lines; a step counts when the box polygon and any boundary line intersect (touching counts).
"""

from __future__ import annotations

import numpy as np

from eval.metrics.plan_geometry import box_corners, ego_boxes
from vad.conventions import MapClass


def boundary_crossings(plan: np.ndarray, map_points: np.ndarray, map_labels: np.ndarray) -> np.ndarray:
    """(T,) bool. plan (T, 2) [m]; map_points (M, P, 2) [m]; map_labels (M,) vad.conventions.MapClass."""
    import shapely

    plan = np.asarray(plan, dtype=np.float64)
    pts = np.asarray(map_points, dtype=np.float64)
    lines = pts[np.asarray(map_labels) == MapClass.BOUNDARY] if len(pts) else pts
    if len(lines) == 0:
        return np.zeros(len(plan), dtype=bool)
    footprints = shapely.polygons(box_corners(ego_boxes(plan, rotate=True)))  # (T,)
    boundaries = shapely.linestrings(lines)  # (B,)
    return shapely.intersects(footprints[:, None], boundaries[None, :]).any(axis=1)
