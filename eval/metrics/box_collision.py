"""Exact heading-aware box overlap between the ego footprint along a plan and GT agents along their futures.

The filter's verifier decides what "collides" means: this metric calls its public check,
`safety.collision.trajectory_collisions` (python-fcl oriented boxes, the ego heading from the direction of
motion, the footprint centred 1.3 m ahead of the rear axle). With `substeps=1` only the waypoints are
checked, as the occupancy metric does; more sub-steps also check the poses between waypoints (the
verifier uses 4), which catches a plan that passes through an agent between two waypoints.
"""

from __future__ import annotations

import numpy as np

from eval.metrics.plan_geometry import agent_boxes_along_future
from vad.conventions import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH, Box


def box_collisions(
    plan: np.ndarray,
    boxes: np.ndarray,
    labels: np.ndarray,
    agent_future: np.ndarray,
    agent_future_mask: np.ndarray,
    class_ids: tuple[int, ...],
    static_motion: float = 0.2,
    substeps: int = 1,
) -> np.ndarray:
    """(T,) bool: the rotated ego footprint at waypoint t (or between t-1 and t) overlaps a GT agent box.

    plan (T, 2) [m]; boxes (A, 9) at t0; agent_future (A, T, 2) [m]; agent_future_mask (A, T); only agents
    of `class_ids` count. Agent yaws follow their motion (eval.metrics.plan_geometry).
    """
    from safety.collision import trajectory_collisions

    keep = np.isin(np.asarray(labels), class_ids)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, len(Box))[keep]
    moved, valid = agent_boxes_along_future(
        b, np.asarray(agent_future)[keep], np.asarray(agent_future_mask)[keep], static_motion
    )
    centres = np.concatenate([b[:, None, [Box.X, Box.Y]], moved[..., :2]], axis=1)  # (A, T+1, 2) from t0
    yaws = np.concatenate([b[:, None, Box.YAW], moved[..., 4]], axis=1)  # (A, T+1)
    ok = np.concatenate([np.ones((len(b), 1), bool), valid], axis=1)
    return trajectory_collisions(
        np.asarray(plan, dtype=np.float64),
        centres,
        yaws,
        b[:, [Box.L, Box.W]],
        ok,
        ego_length=EGO_LENGTH,
        ego_width=EGO_WIDTH,
        rear_axle_to_center=EGO_REAR_AXLE_TO_CENTER,
        substeps=substeps,
    )
