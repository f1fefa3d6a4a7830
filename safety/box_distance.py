"""Exact signed distance between oriented rectangles, vectorised in numpy (the verifier's bulk geometry).

Two convex polygons that do not overlap are closest at a vertex of one and an edge of the other, so the
distance is the smallest distance of a corner of either rectangle to the other rectangle (a point-to-box
distance in that box's own axes). Where they overlap, the
separating-axis theorem gives the penetration depth: the smallest overlap of the two projections over the
four edge normals (in 2-D the minimum translation runs along one of them). This is what python-fcl computes
for two boxes with a tall z extent (safety.collision), at a few microseconds per thousand pairs instead of
tens of microseconds per pair; safety.collision has fcl confirm the pairs a decision hangs on.
"""

from __future__ import annotations

import numpy as np

from safety.poses import box_corners


def _depth(d, ce, se, el, ew, ca, sa, al, aw) -> np.ndarray:
    """Smallest overlap of the two boxes' projections over the four edge normals [m] (> 0: overlapping).

    d: agent centre minus ego centre; (ce, se), (ca, sa): the two headings; el, ew, al, aw: half sizes.
    On an axis of one box, that box projects to its half size and the other to
    half-length * |cos| + half-width * |sin| of the relative heading."""
    c = np.abs(ce * ca + se * sa)  # |cos| and |sin| of the relative heading
    s = np.abs(se * ca - ce * sa)
    overlap = np.minimum(el + al * c + aw * s - np.abs(d[..., 0] * ce + d[..., 1] * se),
                         ew + al * s + aw * c - np.abs(d[..., 1] * ce - d[..., 0] * se))
    overlap = np.minimum(overlap, al + el * c + ew * s - np.abs(d[..., 0] * ca + d[..., 1] * sa))
    return np.minimum(overlap, aw + el * s + ew * c - np.abs(d[..., 1] * ca - d[..., 0] * sa))


def _corner_distance(rel: np.ndarray, cos: np.ndarray, sin: np.ndarray, hl, hw) -> np.ndarray:
    """(...,) smallest distance from the corners `rel` (..., 4, 2), given relative to a rectangle's centre,
    to that rectangle (half-length hl, half-width hw, heading (cos, sin)); zero for a corner inside."""
    x = cos[..., None] * rel[..., 0] + sin[..., None] * rel[..., 1]  # into the rectangle's own axes
    y = -sin[..., None] * rel[..., 0] + cos[..., None] * rel[..., 1]
    gx = np.maximum(np.abs(x) - hl[..., None], 0.0)
    gy = np.maximum(np.abs(y) - hw[..., None], 0.0)
    return np.sqrt((gx * gx + gy * gy).min(axis=-1))


def box_signed_distance(ego_centers: np.ndarray, ego_yaws: np.ndarray, ego_size: tuple[float, float],
                        agent_centers: np.ndarray, agent_yaws: np.ndarray, agent_sizes: np.ndarray,
                        exact_below: np.ndarray | float = np.inf, exact_min: bool = False
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance between the ego box at P poses and A agent boxes at the same P instants.

    ego_centers (P, 2) [m] box centres, ego_yaws (P,) [rad], ego_size (length, width) [m];
    agent_centers (A, P, 2), agent_yaws (A, P), agent_sizes (A, 2).
    Returns (values (A, P) [m], exact (A, P) bool). Positive: the gap between separated boxes; zero:
    touching; negative: minus the penetration depth. Overlaps are always exact; a separated pair is exact
    where a lower bound of its gap (the separating-axis gap, or the enclosing circles' gap) falls below
    `exact_below` (broadcast to (A, P)), elsewhere its value is that lower bound, already >= exact_below.
    `exact_min`: also make the overall minimum exact (the pairs whose bound lies near the smallest value).
    """
    agent_centers = np.asarray(agent_centers, np.float64)
    A, P = agent_centers.shape[:2]
    if A == 0 or P == 0:
        return np.zeros((A, P)), np.ones((A, P), bool)
    ego_centers = np.asarray(ego_centers, np.float64)
    ego_yaws = np.asarray(ego_yaws, np.float64)
    agent_yaws = np.asarray(agent_yaws, np.float64)
    sizes = np.asarray(agent_sizes, np.float64)
    d = agent_centers - ego_centers[None]  # (A, P, 2)
    ce, se = np.cos(ego_yaws)[None], np.sin(ego_yaws)[None]  # (1, P)
    ca, sa = np.cos(agent_yaws), np.sin(agent_yaws)  # (A, P)
    el, ew = 0.5 * float(ego_size[0]), 0.5 * float(ego_size[1])
    al, aw = 0.5 * sizes[:, 0, None], 0.5 * sizes[:, 1, None]  # (A, 1)
    depth = _depth(d, ce, se, el, ew, ca, sa, al, aw)  # (A, P)
    circle = np.linalg.norm(d, axis=-1) - np.hypot(el, ew) - np.hypot(al, aw)
    values = np.where(depth >= 0.0, -depth, np.maximum(-depth, circle))
    exact = depth >= 0.0  # overlaps (and touching) are exact already
    refine = ~exact & (values < np.broadcast_to(exact_below, (A, P)))
    reach = 1.0  # [m] exact_min: bounds within this of the smallest value are refined, growing until it is exact
    while True:
        if refine.any():  # separated and possibly below the threshold: a corner of one box is closest to the other
            ia, ip = np.nonzero(refine)
            e_ctr, e_yaw = ego_centers[ip], ego_yaws[ip]
            a_ctr, a_yaw = agent_centers[ia, ip], agent_yaws[ia, ip]
            n = len(ip)
            ego_c = box_corners(e_ctr, e_yaw, np.full(n, ego_size[0]), np.full(n, ego_size[1]))  # (n, 4, 2)
            ag_c = box_corners(a_ctr, a_yaw, sizes[ia, 0], sizes[ia, 1])
            values[ia, ip] = np.minimum(
                _corner_distance(ego_c - a_ctr[:, None], np.cos(a_yaw), np.sin(a_yaw), al[ia, 0], aw[ia, 0]),
                _corner_distance(ag_c - e_ctr[:, None], np.cos(e_yaw), np.sin(e_yaw), np.full(n, el), np.full(n, ew)))
            exact |= refine
        if not exact_min:
            return values, exact
        lowest = np.unravel_index(int(np.argmin(values)), values.shape)
        if exact[lowest]:
            return values, exact
        refine = ~exact & (values < values[lowest] + reach)
        reach *= 4.0
