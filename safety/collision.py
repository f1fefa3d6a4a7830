"""Exact ego-vs-agent-box clearance with python-fcl: oriented boxes with a tall z extent, broad phase first.

`trajectory_collisions` is the public check the evaluation reuses (heading-aware, continuous along the
trajectory by sub-steps). `pair_clearance` is the shared core: signed distance between the (optionally
inflated) ego footprint and agent boxes, negative = penetration depth [m].
"""

from __future__ import annotations

import fcl
import numpy as np

from safety.input import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH
from safety.poses import headings

Z_EXTENT = 100.0  # [m] box height: tall so that penetration is never measured through the height


def _rot(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _signed_distance(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float:
    req = fcl.CollisionRequest(num_max_contacts=8, enable_contact=True)
    res = fcl.CollisionResult()
    if fcl.collide(a, b, req, res):
        return -max((c.penetration_depth for c in res.contacts), default=0.0)
    return float(fcl.distance(a, b, fcl.DistanceRequest(), fcl.DistanceResult()))


def _lower_bound(ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes) -> np.ndarray:
    """(A, P) [m] a lower bound of the box distance: the circle bound, raised to the separating-axis gap
    where that is positive (the largest gap of the projections on the four edge normals never exceeds
    the Euclidean distance of two separated rectangles). Only decides where fcl must run."""
    r_ego = 0.5 * float(np.hypot(*ego_size))
    r_ag = 0.5 * np.hypot(agent_sizes[:, 0], agent_sizes[:, 1])  # (A,)
    d = agent_centers - ego_centers[None]  # (A, P, 2)
    circle = np.linalg.norm(d, axis=-1) - r_ego - r_ag[:, None]
    ce, se = np.cos(ego_yaws)[None], np.sin(ego_yaws)[None]  # (1, P)
    ca, sa = np.cos(agent_yaws), np.sin(agent_yaws)  # (A, P)
    el, ew = 0.5 * float(ego_size[0]), 0.5 * float(ego_size[1])
    al, aw = 0.5 * agent_sizes[:, 0, None], 0.5 * agent_sizes[:, 1, None]  # (A, 1)
    sat = np.full(circle.shape, -np.inf)
    for ux, uy in ((ce, se), (-se, ce), (ca, sa), (-sa, ca)):  # the four edge normals
        proj = np.abs(ux * d[..., 0] + uy * d[..., 1])
        h_ego = el * np.abs(ux * ce + uy * se) + ew * np.abs(-ux * se + uy * ce)
        h_ag = al * np.abs(ux * ca + uy * sa) + aw * np.abs(-ux * sa + uy * ca)
        sat = np.maximum(sat, proj - h_ego - h_ag)
    # a tiny margin keeps rounding from lifting the bound above the exact distance
    return np.where(sat > 1e-6, np.maximum(circle, sat - 1e-6), circle)


def pair_clearance(ego_centers: np.ndarray, ego_yaws: np.ndarray, ego_size: tuple[float, float],
                   agent_centers: np.ndarray, agent_yaws: np.ndarray, agent_sizes: np.ndarray,
                   exact_below: np.ndarray | float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Signed clearance between the ego box at P poses and A agent boxes at the same P instants.

    ego_centers (P, 2) [m] box centres, ego_yaws (P,) [rad], ego_size (length, width) [m];
    agent_centers (A, P, 2), agent_yaws (A, P), agent_sizes (A, 2).
    A circle / separating-axis bound gives a lower bound for every pair; fcl computes the exact value where that bound is
    below `exact_below` (broadcast to (A, P)). Returns (values (A, P) [m], exact (A, P) bool): where not
    exact, the value is a lower bound that is already >= exact_below.
    """
    A, P = agent_centers.shape[:2]
    if A == 0 or P == 0:
        return np.zeros((A, P)), np.ones((A, P), bool)
    gap = _lower_bound(ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes)
    need = gap < np.broadcast_to(exact_below, (A, P))
    values = gap.copy()
    if need.any():
        ego = fcl.CollisionObject(fcl.Box(float(ego_size[0]), float(ego_size[1]), Z_EXTENT))
        for a in np.unique(np.nonzero(need)[0]):
            ag = fcl.CollisionObject(fcl.Box(float(agent_sizes[a, 0]), float(agent_sizes[a, 1]), Z_EXTENT))
            for p in np.flatnonzero(need[a]):
                ego.setTransform(fcl.Transform(_rot(ego_yaws[p]), [ego_centers[p, 0], ego_centers[p, 1], 0.0]))
                ag.setTransform(fcl.Transform(_rot(agent_yaws[a, p]),
                                              [agent_centers[a, p, 0], agent_centers[a, p, 1], 0.0]))
                values[a, p] = _signed_distance(ego, ag)
    return values, need


def min_clearance(ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes,
                  bound: np.ndarray | float) -> tuple[np.ndarray, float]:
    """Values exact wherever they could fall below `bound` (A, P), plus the exact overall minimum."""
    values, exact = pair_clearance(ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes,
                                   exact_below=bound)
    if values.size == 0:
        return values, np.inf
    ego = None
    while True:  # refine lower bounds until the smallest value is exact
        flat = int(np.argmin(values))
        a, p = np.unravel_index(flat, values.shape)
        if exact[a, p]:
            return values, float(values[a, p])
        if ego is None:
            ego = fcl.CollisionObject(fcl.Box(float(ego_size[0]), float(ego_size[1]), Z_EXTENT))
        ag = fcl.CollisionObject(fcl.Box(float(agent_sizes[a, 0]), float(agent_sizes[a, 1]), Z_EXTENT))
        ego.setTransform(fcl.Transform(_rot(ego_yaws[p]), [ego_centers[p, 0], ego_centers[p, 1], 0.0]))
        ag.setTransform(fcl.Transform(_rot(agent_yaws[a, p]), [agent_centers[a, p, 0], agent_centers[a, p, 1], 0.0]))
        values[a, p] = _signed_distance(ego, ag)
        exact[a, p] = True


def trajectory_collisions(trajectory: np.ndarray, agent_centers: np.ndarray, agent_yaws: np.ndarray,
                          agent_sizes: np.ndarray, agent_valid: np.ndarray | None = None, *,
                          ego_length: float = EGO_LENGTH, ego_width: float = EGO_WIDTH,
                          rear_axle_to_center: float = EGO_REAR_AXLE_TO_CENTER, substeps: int = 4,
                          inflate_front: float = 0.0, inflate_side: float = 0.0) -> np.ndarray:
    """Which future steps the ego footprint overlaps an agent box: exact, heading-aware, continuous.

    trajectory: (T, 2) rear-axle positions [m] (headings then follow the motion, safety.poses) or (T, >=3)
        with the yaw [rad] in column 2; t0 ego frame; the ego starts at the origin with heading 0.
    agent_centers: (A, T+1, 2) [m] box centres at t = 0..T (index 0 = t0); agent_yaws: (A, T+1) [rad];
        agent_sizes: (A, 2) [m] length, width; agent_valid: (A, T+1) bool, None = all valid.
    The ego footprint (ego_length x ego_width, centred rear_axle_to_center ahead of the rear axle,
    optionally inflated by inflate_front at front and back and inflate_side on each side) is checked at
    `substeps` poses per interval (linear interpolation of both, each with its step's heading); an interval
    counts where both of its ends are valid for that agent.
    Returns (T,) bool: True where step t, or a sub-step in the interval (t-1, t], has an overlap
    (touching, distance <= 0, counts).
    """
    traj = np.asarray(trajectory, np.float64)
    T = traj.shape[0]
    yaw = traj[:, 2] if traj.shape[1] >= 3 else headings(traj[:, :2])
    A = agent_centers.shape[0]
    if A == 0 or T == 0:
        return np.zeros(T, bool)
    valid = np.ones((A, T + 1), bool) if agent_valid is None else np.asarray(agent_valid, bool)
    alpha = np.arange(1, substeps + 1) / substeps
    start = np.vstack([np.zeros((1, 2)), traj[:-1, :2]])
    pos = start[:, None] + alpha[None, :, None] * (traj[:, None, :2] - start[:, None])  # (T, S, 2)
    yaws = np.repeat(yaw[:, None], substeps, 1)
    centers = pos + rear_axle_to_center * np.stack([np.cos(yaws), np.sin(yaws)], -1)
    a_prev, a_next = agent_centers[:, :-1], agent_centers[:, 1:]
    a_pos = a_prev[:, :, None] + alpha[None, None, :, None] * (a_next - a_prev)[:, :, None]  # (A, T, S, 2)
    a_yaw = np.repeat(np.asarray(agent_yaws, np.float64)[:, 1:, None], substeps, 2)
    ok = (valid[:, :-1] & valid[:, 1:])[:, :, None].repeat(substeps, 2)  # (A, T, S)
    P = T * substeps
    size = (ego_length + 2 * inflate_front, ego_width + 2 * inflate_side)
    values, _ = pair_clearance(centers.reshape(P, 2), yaws.reshape(P), size, a_pos.reshape(A, P, 2),
                               a_yaw.reshape(A, P), np.asarray(agent_sizes, np.float64), exact_below=1e-9)
    hit = (values <= 0.0) & ok.reshape(A, P)
    return hit.reshape(A, T, substeps).any(axis=(0, 2))
