"""Exact heading-aware box overlap between the ego footprint along a plan and GT agents along their futures.

The filter's verifier is the reference for "collides"; until it exposes a public collision function this
module asks python-fcl directly, with the same footprint convention (eval.metrics.plan_geometry): oriented
2D boxes as fcl boxes of equal height in one plane. Note: switch to the verifier's function once it exists.
"""

from __future__ import annotations

import numpy as np

from eval.metrics.plan_geometry import agent_boxes_along_future, ego_boxes


def _fcl_object(box: np.ndarray):
    import fcl  # python-fcl: exact convex overlap tests

    c, s = np.cos(box[4] / 2), np.sin(box[4] / 2)
    tf = fcl.Transform(np.array([c, 0.0, 0.0, s]), np.array([box[0], box[1], 0.0]))  # quaternion (w, x, y, z)
    return fcl.CollisionObject(fcl.Box(float(box[2]), float(box[3]), 1.0), tf)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two oriented boxes (5,) overlap (touching counts)."""
    import fcl

    result = fcl.CollisionResult()
    return fcl.collide(_fcl_object(a), _fcl_object(b), fcl.CollisionRequest(), result) > 0


def box_collisions(
    plan: np.ndarray,
    boxes: np.ndarray,
    labels: np.ndarray,
    agent_future: np.ndarray,
    agent_future_mask: np.ndarray,
    class_ids: tuple[int, ...],
    static_motion: float = 0.2,
) -> np.ndarray:
    """(T,) bool: the rotated ego footprint at waypoint t overlaps a GT agent box (of `class_ids`) at t."""
    keep = np.isin(np.asarray(labels), class_ids)
    moved, valid = agent_boxes_along_future(
        np.asarray(boxes)[keep],
        np.asarray(agent_future)[keep],
        np.asarray(agent_future_mask)[keep],
        static_motion,
    )
    ego = ego_boxes(plan, rotate=True)
    hits = np.zeros(len(ego), dtype=bool)
    for t, e in enumerate(ego):
        reach = np.hypot(e[2], e[3]) / 2
        for agent in moved[valid[:, t], t]:
            if np.hypot(*(agent[:2] - e[:2])) > reach + np.hypot(agent[2], agent[3]) / 2:
                continue  # bounding circles apart
            if boxes_overlap(e, agent):
                hits[t] = True
                break
    return hits
