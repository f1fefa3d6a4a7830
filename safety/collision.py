"""Exact ego-vs-agent-box clearance: the rectangle geometry in numpy, python-fcl on the pairs that decide.

`trajectory_collisions` is the public check the evaluation reuses (heading-aware, continuous along the
trajectory by sub-steps). `pair_clearance` is the shared core: signed distance between the (optionally
inflated) ego footprint and agent boxes, negative = penetration depth [m]. Every pair gets the exact
rectangle distance from safety.box_distance (a compiled loop); fcl (oriented boxes with a tall z
extent) recomputes the pairs within CONFIRM_BAND of the threshold being decided and the overall minimum,
so each pass/fail decision and each reported margin is fcl's own number.
"""

from __future__ import annotations

import math

import fcl
import numpy as np

from safety.box_distance import box_signed_distances
from safety.input import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH
from safety.poses import headings

Z_EXTENT = 100.0  # [m] box height: tall so that penetration is never measured through the height
# [m] pairs this close to the threshold being decided are recomputed by fcl (the compiled values equal
# fcl's to 1e-14 m on 80,000 random pairs, overlapping ones included; the map's band is the same)
CONFIRM_BAND = 1e-6


_COLLIDE = fcl.CollisionRequest(num_max_contacts=8, enable_contact=True)
_DISTANCE = fcl.DistanceRequest()


def _place(obj: fcl.CollisionObject, yaw: float, x: float, y: float) -> None:
    """Move `obj` to a planar pose: the rotation about z as a unit quaternion (w, x, y, z), set in place
    (python-fcl takes that several times faster than a new transform from a rotation matrix)."""
    h = 0.5 * float(yaw)
    obj.setQuatRotation(np.array([math.cos(h), 0.0, 0.0, math.sin(h)]))
    obj.setTranslation(np.array([float(x), float(y), 0.0]))


def _signed_distance(a: fcl.CollisionObject, b: fcl.CollisionObject, hint: float = 0.0) -> float:
    """fcl's signed distance of two boxes (negative: minus the penetration depth). `hint`: the compiled
    value; where it puts the boxes apart by more than CONFIRM_BAND, fcl's distance alone answers (the
    collision test first would say free: the two agree to 1e-14 m), unless fcl finds them closer than that."""
    if hint > CONFIRM_BAND:
        d = float(fcl.distance(a, b, _DISTANCE, fcl.DistanceResult()))
        if d > CONFIRM_BAND:
            return d
    res = fcl.CollisionResult()
    if fcl.collide(a, b, _COLLIDE, res):
        return -max((c.penetration_depth for c in res.contacts), default=0.0)
    # fcl.distance answers -1 for "in contact": boxes exactly touching, which collide() just called free
    return max(float(fcl.distance(a, b, _DISTANCE, fcl.DistanceResult())), 0.0)


def _fcl_pairs(pairs, ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes, values) -> None:
    """fcl's signed distance for the (agent, pose) `pairs`, written into `values` (A, P) (read first: the
    compiled values there choose fcl's first call, see `_signed_distance`)."""
    ego = fcl.CollisionObject(fcl.Box(float(ego_size[0]), float(ego_size[1]), Z_EXTENT))
    boxes: dict[int, fcl.CollisionObject] = {}
    for a, p in pairs:
        ag = boxes.get(a)
        if ag is None:
            ag = boxes[a] = fcl.CollisionObject(fcl.Box(float(agent_sizes[a, 0]), float(agent_sizes[a, 1]), Z_EXTENT))
        _place(ego, ego_yaws[p], ego_centers[p, 0], ego_centers[p, 1])
        _place(ag, agent_yaws[a, p], agent_centers[a, p, 0], agent_centers[a, p, 1])
        values[a, p] = _signed_distance(ego, ag, values[a, p])  # the compiled value as the hint


def pair_clearance(ego_centers: np.ndarray, ego_yaws: np.ndarray, ego_size: tuple[float, float],
                   agent_centers: np.ndarray, agent_yaws: np.ndarray, agent_sizes: np.ndarray,
                   threshold: np.ndarray | float = np.inf) -> np.ndarray:
    """Signed clearance between the ego box at P poses and A agent boxes at the same P instants.

    ego_centers (P, 2) [m] box centres, ego_yaws (P,) [rad], ego_size (length, width) [m];
    agent_centers (A, P, 2), agent_yaws (A, P), agent_sizes (A, 2).
    The exact rectangle distance (safety.box_distance) of every pair; fcl recomputes the pairs within
    CONFIRM_BAND of `threshold` (broadcast to (A, P)), where the decision hangs on the value. Returns
    values (A, P) [m].
    """
    return pair_clearances(ego_centers, ego_yaws, (ego_size,), agent_centers, agent_yaws, agent_sizes,
                           (threshold,))[0]


def pair_clearances(ego_centers, ego_yaws, ego_sizes, agent_centers, agent_yaws, agent_sizes,
                    thresholds) -> list[np.ndarray]:
    """`pair_clearance` for K ego sizes and their thresholds at once (one compiled pass over the pairs):
    a list of K values (A, P), each the same as its own call."""
    agent_centers = np.asarray(agent_centers, np.float64)
    A, P = agent_centers.shape[:2]
    if A == 0 or P == 0:
        return [np.zeros((A, P)) for _ in ego_sizes]
    ego_centers = np.asarray(ego_centers, np.float64)
    out = list(box_signed_distances(ego_centers, ego_yaws, ego_sizes, agent_centers, agent_yaws, agent_sizes))
    for values, size, threshold in zip(out, ego_sizes, thresholds, strict=True):
        if isinstance(threshold, float) and math.isinf(threshold):
            continue  # an infinite threshold decides nothing (the values are finite)
        close = np.abs(values - threshold) <= CONFIRM_BAND
        if close.any():
            _fcl_pairs(zip(*np.nonzero(close), strict=True), ego_centers, ego_yaws, size, agent_centers,
                       agent_yaws, agent_sizes, values)
    return out


def min_clearance(ego_centers, ego_yaws, ego_size, agent_centers, agent_yaws, agent_sizes,
                  bound: np.ndarray | float, confirm_min_below: float = np.inf) -> tuple[np.ndarray, float]:
    """Values (A, P), fcl's near `bound`, plus the overall minimum: fcl's wherever it is at or below
    `confirm_min_below` (default always; above it, the exact rectangle distance, equal to fcl's to 1e-9 m)."""
    return min_clearances(ego_centers, ego_yaws, (ego_size,), agent_centers, agent_yaws, agent_sizes, (bound,),
                          (confirm_min_below,))[0]


def min_clearances(ego_centers, ego_yaws, ego_sizes, agent_centers, agent_yaws, agent_sizes, bounds,
                   confirm_min_below) -> list[tuple[np.ndarray, float]]:
    """`min_clearance` for K ego sizes, their bounds and confirmation limits at once (one compiled pass):
    a list of K (values, minimum), each the same as its own call."""
    out = []
    values_k = pair_clearances(ego_centers, ego_yaws, ego_sizes, agent_centers, agent_yaws, agent_sizes, bounds)
    for values, size, below in zip(values_k, ego_sizes, confirm_min_below, strict=True):
        if values.size == 0:
            out.append((values, np.inf))
            continue
        a, p = divmod(int(values.argmin()), values.shape[1])  # the first smallest, as np.unravel_index
        if values[a, p] <= below:
            _fcl_pairs([(a, p)], ego_centers, ego_yaws, size, agent_centers, agent_yaws, agent_sizes, values)
        out.append((values, float(values.min())))
    return out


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
    values = pair_clearance(centers.reshape(P, 2), yaws.reshape(P), size, a_pos.reshape(A, P, 2),
                            a_yaw.reshape(A, P), np.asarray(agent_sizes, np.float64), threshold=1e-9)
    hit = (values <= 0.0) & ok.reshape(A, P)
    return hit.reshape(A, T, substeps).any(axis=(0, 2))
