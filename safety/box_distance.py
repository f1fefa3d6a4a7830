"""Exact signed distance between oriented rectangles, a compiled loop (numba; the verifier's bulk geometry).

Two convex polygons that do not overlap are closest at a vertex of one and an edge of the other, so the
distance is the smallest distance of a corner of either rectangle to the other rectangle (a point-to-box
distance in that box's own axes). Where they overlap, the
separating-axis theorem gives the penetration depth: the smallest overlap of the two projections over the
four edge normals (in 2-D the minimum translation runs along one of them). This is what python-fcl computes
for two boxes with a tall z extent (safety.collision), at about a microsecond per hundred pairs instead of
tens of microseconds per pair; safety.collision has fcl confirm the pairs a decision hangs on.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_SX = np.array([1.0, -1.0, -1.0, 1.0])  # corner signs, counter-clockwise from front-left
_SY = np.array([1.0, 1.0, -1.0, -1.0])


@njit(cache=True, inline="always")
def _pair_value(ex, ey, ce, se, el, ew, ax, ay, ca, sa, al, aw, sx, sy):  # pragma: no cover
    """The signed distance of one pair: ego box (centre, cos / sin of its yaw, half sizes) and agent box."""
    dx, dy = ax - ex, ay - ey
    c = abs(ce * ca + se * sa)  # |cos| and |sin| of the relative heading
    s = abs(se * ca - ce * sa)
    # the smallest overlap of the projections over the four edge normals (> 0: overlapping)
    depth = min(el + al * c + aw * s - abs(dx * ce + dy * se), ew + al * s + aw * c - abs(dy * ce - dx * se),
                al + el * c + ew * s - abs(dx * ca + dy * sa), aw + el * s + ew * c - abs(dy * ca - dx * sa))
    if depth >= 0.0:
        return -depth
    best = np.inf  # separated: the nearest corner of either box to the other box
    for k in range(4):
        # ego corner k relative to the agent centre, in the agent's axes
        qx = ex + ce * el * sx[k] - se * ew * sy[k] - ax
        qy = ey + se * el * sx[k] + ce * ew * sy[k] - ay
        gx = max(abs(ca * qx + sa * qy) - al, 0.0)
        gy = max(abs(-sa * qx + ca * qy) - aw, 0.0)
        best = min(best, gx * gx + gy * gy)
        # agent corner k relative to the ego centre, in the ego's axes
        qx = ax + ca * al * sx[k] - sa * aw * sy[k] - ex
        qy = ay + sa * al * sx[k] + ca * aw * sy[k] - ey
        gx = max(abs(ce * qx + se * qy) - el, 0.0)
        gy = max(abs(-se * qx + ce * qy) - ew, 0.0)
        best = min(best, gx * gx + gy * gy)
    return np.sqrt(best)


@njit(cache=True)
def _pair_kernel(ego_centers, ego_yaws, half_sizes, agent_centers, agent_yaws, sizes, sx, sy):  # pragma: no cover
    """(K, A, P) signed distances of every pair for each of K ego half sizes (K, 2) (one pass)."""
    K = half_sizes.shape[0]
    A, P = agent_centers.shape[0], agent_centers.shape[1]
    out = np.empty((K, A, P))
    for p in range(P):
        ce, se = np.cos(ego_yaws[p]), np.sin(ego_yaws[p])
        ex, ey = ego_centers[p, 0], ego_centers[p, 1]
        for i in range(A):
            al, aw = 0.5 * sizes[i, 0], 0.5 * sizes[i, 1]
            ca, sa = np.cos(agent_yaws[i, p]), np.sin(agent_yaws[i, p])
            for k in range(K):
                out[k, i, p] = _pair_value(ex, ey, ce, se, half_sizes[k, 0], half_sizes[k, 1], agent_centers[i, p, 0],
                                           agent_centers[i, p, 1], ca, sa, al, aw, sx, sy)
    return out


def box_signed_distance(ego_centers: np.ndarray, ego_yaws: np.ndarray, ego_size: tuple[float, float],
                        agent_centers: np.ndarray, agent_yaws: np.ndarray, agent_sizes: np.ndarray) -> np.ndarray:
    """Signed distance between the ego box at P poses and A agent boxes at the same P instants.

    ego_centers (P, 2) [m] box centres, ego_yaws (P,) [rad], ego_size (length, width) [m];
    agent_centers (A, P, 2), agent_yaws (A, P), agent_sizes (A, 2).
    Returns values (A, P) [m], every pair exact: positive the gap between separated boxes, zero touching,
    negative minus the penetration depth.
    """
    return box_signed_distances(ego_centers, ego_yaws, (ego_size,), agent_centers, agent_yaws, agent_sizes)[0]


def box_signed_distances(ego_centers: np.ndarray, ego_yaws: np.ndarray, ego_sizes, agent_centers: np.ndarray,
                         agent_yaws: np.ndarray, agent_sizes: np.ndarray) -> np.ndarray:
    """`box_signed_distance` for K ego sizes ((length, width) each) at once: (K, A, P) [m], each the same
    numbers as its own call."""
    agent_centers = np.asarray(agent_centers, np.float64)
    A, P = agent_centers.shape[:2]
    K = len(ego_sizes)
    if A == 0 or P == 0:
        return np.zeros((K, A, P))
    half = np.array([[0.5 * float(length), 0.5 * float(width)] for length, width in ego_sizes])
    return _pair_kernel(np.ascontiguousarray(ego_centers, np.float64), np.ascontiguousarray(ego_yaws, np.float64),
                        half, np.ascontiguousarray(agent_centers), np.ascontiguousarray(agent_yaws, np.float64),
                        np.ascontiguousarray(agent_sizes, np.float64), _SX, _SY)
