"""The direction constraint's compiled bulk (safety.check): the heading margin of every footprint pose
against every divider within reach, and which of those values shapely must recompute.

One compiled pass does what was a dozen numpy calls per verification (at a few dividers and ~20 poses
their per-call overhead, not the arithmetic, was the cost), with the same arithmetic: the exact box-to-
polyline distance (safety.polyline_distance), the divider's local direction by its chord at the nearest
point, the heading error modulo pi, and the confirmation rule of safety.check. safety.check keeps the
shapely part and the per-pose minimum after it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from safety.polyline_distance import Polylines, box_polyline_kernel, chord_direction

TWO_PI = 2 * np.pi


@njit(cache=True, inline="always")
def _wrap(x):  # pragma: no cover (compiled)
    """To (-pi, pi]: pi - mod(pi - x, 2 pi) with numpy's floating mod (the sign of the divisor)."""
    y = np.pi - x
    r = np.fmod(y, TWO_PI)
    if r != 0.0:
        if r < 0.0:
            r += TWO_PI
    else:
        r = 0.0
    return np.pi - r


@njit(cache=True)
def _heading_kernel(a, b, first, bounds, s0, seg_length, length, last, offset, keys, lines, centers, yaws, hl, hw,
                    radius, band, chord, max_error, bound, tol, confirm_min_below):  # pragma: no cover (compiled)
    # only pairs within radius + band count: farther segments are skipped (their pairs come back inf); the
    # margin of 1e-6 m keeps the skip test's rounding from dropping a segment just inside
    dist, seg, par = box_polyline_kernel(a, b, first, bounds, lines, centers, yaws, hl, hw, radius + band + 1e-6)  # (L, P)
    L, P = dist.shape
    n = 0
    for i in range(L):
        for p in range(P):
            n += dist[i, p] <= radius + band
    li = np.empty(n, np.int64)
    pi = np.empty(n, np.int64)
    d = np.empty(n)
    margin = np.empty(n)
    inside = np.empty(n, np.bool_)
    confirm = np.empty(n, np.bool_)
    per_pose = np.full(P, np.inf)
    k = 0
    for i in range(L):  # the pairs in numpy's nonzero order (divider-major)
        for p in range(P):
            if not dist[i, p] <= radius + band:
                continue
            j, t = seg[i, p], par[i, p]
            px, py = a[j, 0] + t * (b[j, 0] - a[j, 0]), a[j, 1] + t * (b[j, 1] - a[j, 1])
            err = abs(_wrap(yaws[p] - chord_direction(a, b, s0, seg_length, length, first, last, offset, keys,
                                                      lines[i], j, px, py, chord)))
            m = max_error - min(err, np.pi - err)
            li[k], pi[k], d[k], margin[k] = i, p, dist[i, p], m
            inside[k] = dist[i, p] <= radius
            if inside[k] and m < per_pose[p]:
                per_pose[p] = m
            confirm[k] = abs(dist[i, p] - radius) <= band or abs(m - (bound[p] - tol)) <= band
            k += 1
    worst, lowest = -1, np.inf
    for p in range(P):
        if per_pose[p] < lowest:
            worst, lowest = p, per_pose[p]
    if worst >= 0 and lowest <= confirm_min_below:
        for k in range(n):
            if pi[k] == worst and inside[k] and margin[k] == lowest:
                confirm[k] = True
    for k in range(n):
        confirm[k] = confirm[k] and d[k] > band  # where they meet, the point where the divider enters decides
    return li, pi, d, margin, inside, confirm, per_pose


def heading_pairs(poly: Polylines, lines: np.ndarray, centers: np.ndarray, yaws: np.ndarray, half_length: float,
                  half_width: float, radius: float, band: float, chord: float, max_error: float, bound: np.ndarray,
                  tol: float, confirm_min_below: float):
    """Every (divider, pose) pair whose footprint distance is within `radius` + `band` [m].

    poly: the dividers; lines (D,) the indices measured; centers (P, 2) [m], yaws (P,) [rad] the footprint
    poses, half sizes [m]; bound (P,) the margin's lower bound per pose; tol the verifier's tolerance.
    Returns, per pair (divider-major, as numpy's nonzero of a (D, P) mask): its row in `lines` and its pose
    (int arrays), the distance [m], the heading margin max_error - |heading error modulo pi| [rad] at the
    divider's local direction (its chord of `chord` [m] either side of the nearest point), whether it is
    within the radius, whether shapely must recompute it (within `band` of the radius or of bound - tol,
    or the smallest margin where that is at or below `confirm_min_below`; never where the footprint meets
    the divider); and the per-pose minimum margin over the pairs within the radius (P,), inf where none.
    """
    last, offset, keys = poly._arc_keys
    return _heading_kernel(poly.a, poly.b, poly.first, poly.bounds, poly.s0, poly.seg_length, poly.length, last,
                           offset, keys,
                           np.asarray(lines, np.int64), np.ascontiguousarray(centers, np.float64),
                           np.ascontiguousarray(yaws, np.float64), float(half_length), float(half_width),
                           float(radius), float(band), float(chord), float(max_error),
                           np.ascontiguousarray(bound, np.float64), float(tol), float(confirm_min_below))
