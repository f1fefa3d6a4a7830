"""Distances from oriented boxes to polylines, and path crossings, compiled (the verifier's bulk map
geometry; safety.check has shapely confirm the values a decision hangs on).

A scene's polylines become one array of segments (`Polylines`, contiguous per polyline), and a compiled
loop (numba: at this size numpy's per-call overhead, not arithmetic, would dominate) measures a footprint at
P poses against every segment of every polyline, skipping a segment wherever the box centre's distance to
it minus the half diagonal cannot beat the best so far. Box-to-segment distance, in the box's own axes:
zero where the segment meets the box (no separating axis among the box's two axes and the segment's
normal), otherwise the smallest of the two endpoint-to-box distances and the four corner-to-segment
distances (two disjoint convex sets are closest at a vertex of one of them). A polyline's distance is the minimum over its segments; the nearest point
comes with it, and its arc length gives the polyline's local direction as shapely's chord would.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

DEGENERATE = 1e-9  # [m] consecutive points closer than this are one point (GEOS turns NaN on them)
INTERSECT_TOL = 1e-9  # relative orientation below which a crossing is undecided (shapely decides)


@dataclass(frozen=True)
class Polylines:
    """L polylines as S segments, contiguous per polyline (a lone point is one zero-length segment)."""

    a: np.ndarray  # (S, 2) [m] segment starts
    b: np.ndarray  # (S, 2) [m] segment ends
    line: np.ndarray  # (S,) polyline of each segment
    first: np.ndarray  # (L,) index of each polyline's first segment
    s0: np.ndarray  # (S,) [m] arc length of the segment start along its polyline
    length: np.ndarray  # (L,) [m] polyline length
    bounds: np.ndarray  # (L, 4) xmin, ymin, xmax, ymax

    def __len__(self) -> int:
        return len(self.first)

    @cached_property
    def seg_length(self) -> np.ndarray:
        return np.linalg.norm(self.b - self.a, axis=1)

    @cached_property
    def _arc_keys(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per polyline the last segment and an offset that keeps the polylines apart in one sorted key
        (segment start arc length + its polyline's offset), for `local_direction`."""
        last = np.append(self.first[1:], len(self.a)) - 1
        offset = np.concatenate([[0.0], np.cumsum(self.length + 1.0)[:-1]])
        return last, offset, self.s0 + offset[self.line]


@njit(cache=True)
def near_bounds(bounds, bbox, dist):  # pragma: no cover (compiled)
    """(L,) bool: lines whose bounding box (L, 4) (xmin, ymin, xmax, ymax) comes within `dist` [m] of
    `bbox` (4,)."""
    L = bounds.shape[0]
    out = np.empty(L, np.bool_)
    x0, y0, x1, y1 = bbox[0] - dist, bbox[1] - dist, bbox[2] + dist, bbox[3] + dist
    for i in range(L):
        out[i] = bounds[i, 0] <= x1 and bounds[i, 2] >= x0 and bounds[i, 1] <= y1 and bounds[i, 3] >= y0
    return out


@njit(cache=True)
def _drop_repeats_kernel(p, tol):  # pragma: no cover (compiled)
    """numpy's arithmetic: a point is kept where sqrt(dx^2 + dy^2) to the point before it exceeds `tol`."""
    N = p.shape[0]
    keep = np.ones(N, np.bool_)
    for k in range(1, N):
        dx, dy = p[k, 0] - p[k - 1, 0], p[k, 1] - p[k - 1, 1]
        keep[k] = np.sqrt(dx * dx + dy * dy) > tol
    return p[keep]


def drop_repeats(points: np.ndarray) -> np.ndarray:
    """(N', 2) `points` (N, 2) without consecutive points closer than DEGENERATE (each compared with the
    point just before it, kept or not)."""
    p = np.ascontiguousarray(points, np.float64).reshape(-1, 2)
    return _drop_repeats_kernel(p, DEGENERATE) if len(p) else p


@njit(cache=True)
def _segments_kernel(pts, count, tol):  # pragma: no cover (compiled)
    """Consecutive points closer than `tol` to the point before them dropped (per polyline), a lone point
    doubled into one zero-length segment; the segments, their polyline, arc-length start and each polyline's
    first segment and bounds. numpy's arithmetic: lengths sqrt(dx^2 + dy^2), arc lengths a running sum."""
    L = count.shape[0]
    N = pts.shape[0]
    keep = np.zeros(N, np.bool_)
    kept = np.zeros(L, np.int64)
    k0 = 0
    for i in range(L):
        for k in range(k0, k0 + count[i]):
            if k == k0:
                keep[k] = True
            else:
                dx, dy = pts[k, 0] - pts[k - 1, 0], pts[k, 1] - pts[k - 1, 1]
                keep[k] = np.sqrt(dx * dx + dy * dy) > tol
            kept[i] += keep[k]
        k0 += count[i]
    S = 0
    for i in range(L):
        S += max(kept[i] - 1, 1)
    a = np.empty((S, 2))
    b = np.empty((S, 2))
    line = np.empty(S, np.int64)
    first = np.empty(L, np.int64)
    seg = np.empty(S)
    bounds = np.empty((L, 4))
    j, k0 = 0, 0
    for i in range(L):
        first[i] = j
        px, py = 0.0, 0.0
        n = 0
        for k in range(k0, k0 + count[i]):
            if not keep[k]:
                continue
            x, y = pts[k, 0], pts[k, 1]
            if n == 0:
                bounds[i, 0], bounds[i, 1], bounds[i, 2], bounds[i, 3] = x, y, x, y
            else:
                bounds[i, 0], bounds[i, 1] = min(bounds[i, 0], x), min(bounds[i, 1], y)
                bounds[i, 2], bounds[i, 3] = max(bounds[i, 2], x), max(bounds[i, 3], y)
                a[j, 0], a[j, 1], b[j, 0], b[j, 1], line[j] = px, py, x, y, i
                j += 1
            px, py = x, y
            n += 1
        if n == 1:  # a lone point: one zero-length segment
            a[j, 0], a[j, 1], b[j, 0], b[j, 1], line[j] = px, py, px, py, i
            j += 1
        k0 += count[i]
    end = np.empty(S)
    total = 0.0
    for j in range(S):
        dx, dy = b[j, 0] - a[j, 0], b[j, 1] - a[j, 1]
        seg[j] = np.sqrt(dx * dx + dy * dy)
        total += seg[j]
        end[j] = total
    s0 = np.empty(S)
    for j in range(S):
        f = first[line[j]]
        s0[j] = end[j] - seg[j] - (end[f] - seg[f])
    return a, b, line, first, s0, seg, bounds


def make_polylines(points: list[np.ndarray]) -> Polylines:
    """From a list of (N_i, 2) point arrays (N_i >= 1), repeated consecutive points dropped; one compiled
    pass over all polylines."""
    L = len(points)
    if L == 0:
        z = np.zeros((0, 2))
        return Polylines(z, z, np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros((0, 4)))
    arrs = [p if type(p) is np.ndarray and p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 2
            else np.asarray(p, np.float64).reshape(-1, 2) for p in points]  # most are (N_i, 2) already
    lens = [len(p) for p in arrs]
    if 0 in lens:
        raise ValueError(f"polyline {lens.index(0)} has no points")
    a, b, line, first, s0, seg, bounds = _segments_kernel(np.concatenate(arrs), np.array(lens, np.int64), DEGENERATE)
    return Polylines(a, b, line, first, s0, np.add.reduceat(seg, first), bounds)


@njit(cache=True)
def box_polyline_kernel(a, b, first, bounds, lines, centers, yaws, hl, hw, cutoff):  # pragma: no cover (compiled)
    """`cutoff` [m]: segments that cannot come closer than it are skipped (and whole polylines whose
    bounding box `bounds` (L, 4) cannot), so a pair whose distance is below it gets the same distance,
    segment and parameter as without one; any other pair a value at or above it (inf where every segment
    was skipped). np.inf: every pair exact."""
    S, P = a.shape[0], centers.shape[0]
    L = lines.shape[0]
    dist = np.empty((L, P))
    seg = np.empty((L, P), np.int64)
    par = np.empty((L, P))
    diag = np.sqrt(hl * hl + hw * hw)
    kx = np.array([hl, -hl, -hl, hl])  # the corners, counter-clockwise from front-left
    ky = np.array([hw, hw, -hw, -hw])
    for p in range(P):
        c, s = np.cos(yaws[p]), np.sin(yaws[p])
        for i in range(L):
            li = lines[i]
            j1 = first[li + 1] if li + 1 < first.shape[0] else S
            best, bj, bt = np.inf, first[li], 0.0
            if cutoff < np.inf:  # the centre's distance to the bounding box minus the half diagonal
                gx = max(bounds[li, 0] - centers[p, 0], centers[p, 0] - bounds[li, 2], 0.0)
                gy = max(bounds[li, 1] - centers[p, 1], centers[p, 1] - bounds[li, 3], 0.0)
                if np.sqrt(gx * gx + gy * gy) - diag >= cutoff:
                    j1 = first[li]  # no segment of it can come within the cutoff
            for j in range(first[li], j1):
                dx, dy = a[j, 0] - centers[p, 0], a[j, 1] - centers[p, 1]
                px, py = c * dx + s * dy, -s * dx + c * dy  # segment start in the box's own axes
                dx, dy = b[j, 0] - centers[p, 0], b[j, 1] - centers[p, 1]
                qx, qy = c * dx + s * dy, -s * dx + c * dy
                vx, vy = qx - px, qy - py
                vv = vx * vx + vy * vy
                t0 = 0.0 if vv <= 0.0 else min(max(-(px * vx + py * vy) / vv, 0.0), 1.0)
                ex, ey = px + t0 * vx, py + t0 * vy
                if np.sqrt(ex * ex + ey * ey) - diag >= min(best, cutoff):  # the centre's distance minus the half diagonal
                    continue
                sep = max(px, qx) < -hl or min(px, qx) > hl or max(py, qy) < -hw or min(py, qy) > hw
                if not sep:  # the segment's own normal
                    npos, nneg = 0, 0
                    for k in range(4):
                        side = vx * (ky[k] - py) - vy * (kx[k] - px)
                        npos += side > 0.0
                        nneg += side < 0.0
                    sep = npos == 4 or nneg == 4
                if not sep:  # they meet: where the segment enters the box (Liang-Barsky)
                    d, tt = 0.0, 0.0
                    if vx != 0.0:
                        tt = max(tt, min((-hl - px) / vx, (hl - px) / vx))
                    if vy != 0.0:
                        tt = max(tt, min((-hw - py) / vy, (hw - py) / vy))
                    tt = min(tt, 1.0)
                else:  # the nearest of the two endpoints to the box and the four corners to the segment
                    gx, gy = max(abs(px) - hl, 0.0), max(abs(py) - hw, 0.0)
                    d, tt = np.sqrt(gx * gx + gy * gy), 0.0
                    gx, gy = max(abs(qx) - hl, 0.0), max(abs(qy) - hw, 0.0)
                    dq = np.sqrt(gx * gx + gy * gy)
                    if dq < d:
                        d, tt = dq, 1.0
                    for k in range(4):
                        tk = 0.0 if vv <= 0.0 else min(max(((kx[k] - px) * vx + (ky[k] - py) * vy) / vv, 0.0), 1.0)
                        ex, ey = px + tk * vx - kx[k], py + tk * vy - ky[k]
                        dk = np.sqrt(ex * ex + ey * ey)
                        if dk < d:
                            d, tt = dk, tk
                if d < best:
                    best, bj, bt = d, j, tt
            dist[i, p], seg[i, p], par[i, p] = best, bj, bt
    return dist, seg, par


def box_polyline_distance(poly: Polylines, centers: np.ndarray, yaws: np.ndarray, half_length: float,
                          half_width: float, lines: np.ndarray | None = None, points: bool = True
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Exact distance from boxes at P poses to L polylines (zero where they meet).

    centers (P, 2) [m] box centres, yaws (P,) [rad], half sizes [m]; `lines`: indices of the polylines to
    measure (default all; L = their count, rows in that order).
    Returns dist (L, P) [m], the nearest segment (L, P) (the first, on ties) and the nearest point on the
    polyline (L, P, 2) [m] (where the box and the polyline meet, the point where that segment enters the box;
    None unless `points`).
    """
    lines = np.arange(len(poly)) if lines is None else np.asarray(lines, np.int64)
    L, P = len(lines), len(centers)
    if L == 0 or P == 0:
        return np.zeros((L, P)), np.zeros((L, P), int), np.zeros((L, P, 2)) if points else None
    dist, seg, t = box_polyline_kernel(poly.a, poly.b, poly.first, poly.bounds, lines,
                                        np.ascontiguousarray(centers, np.float64),
                                        np.ascontiguousarray(yaws, np.float64), float(half_length),
                                        float(half_width), np.inf)
    if not points:
        return dist, seg, None
    return dist, seg, poly.a[seg] + t[..., None] * (poly.b[seg] - poly.a[seg])


@njit(cache=True, inline="always")
def chord_direction(a, b, s0, seg_length, length, first, last, offset, keys, li, j, px, py, chord
                    ):  # pragma: no cover (compiled)
    """[rad] direction of polyline `li` at the point (px, py) on its segment `j`: the chord from `chord`
    before to `chord` after it along the line, clipped to its ends (the arrays of `local_direction`)."""
    dx, dy = px - a[j, 0], py - a[j, 1]
    s = s0[j] + np.sqrt(dx * dx + dy * dy)  # the point's arc length along its polyline
    ex, ey = np.empty(2), np.empty(2)
    for e in range(2):
        v = min(max(s - chord if e == 0 else s + chord, 0.0), length[li])
        k = np.searchsorted(keys, v + offset[li], side="right") - 1  # the segment holding arc length v
        k = min(max(k, first[li]), last[li])
        frac = (v - s0[k]) / seg_length[k] if seg_length[k] > 0.0 else 0.0
        frac = min(max(frac, 0.0), 1.0)
        ex[e] = a[k, 0] + frac * (b[k, 0] - a[k, 0])
        ey[e] = a[k, 1] + frac * (b[k, 1] - a[k, 1])
    return np.arctan2(ey[1] - ey[0], ex[1] - ex[0])


@njit(cache=True)
def _direction_kernel(a, b, s0, seg_length, length, first, last, offset, keys, line, seg, point, chord
                      ):  # pragma: no cover (compiled)
    out = np.empty(line.shape[0])
    for i in range(line.shape[0]):
        out[i] = chord_direction(a, b, s0, seg_length, length, first, last, offset, keys, line[i], seg[i],
                                 point[i, 0], point[i, 1], chord)
    return out


def local_direction(poly: Polylines, line: np.ndarray, seg: np.ndarray, point: np.ndarray,
                    chord: float = 0.05) -> np.ndarray:
    """(N,) [rad] direction of polyline `line` at `point` (on its segment `seg`): the chord from `chord`
    before to `chord` after it along the line (clipped to the line's ends)."""
    if len(line) == 0:
        return np.zeros(0)
    last, offset, keys = poly._arc_keys
    return _direction_kernel(poly.a, poly.b, poly.s0, poly.seg_length, poly.length, poly.first, last, offset, keys,
                             np.asarray(line, np.int64), np.asarray(seg, np.int64),
                             np.ascontiguousarray(point, np.float64), float(chord))


@njit(cache=True)
def _crossing_kernel(a, b, first, lines, path, tol):  # pragma: no cover (compiled)
    S, N = a.shape[0], path.shape[0] - 1
    meets = np.zeros(lines.shape[0], np.bool_)
    undecided = np.zeros(lines.shape[0], np.bool_)
    for i in range(lines.shape[0]):
        li = lines[i]
        j1 = first[li + 1] if li + 1 < first.shape[0] else S
        for j in range(first[li], j1):
            qx0, qy0, qx1, qy1 = a[j, 0], a[j, 1], b[j, 0], b[j, 1]
            lq = np.sqrt((qx1 - qx0) ** 2 + (qy1 - qy0) ** 2)
            for k in range(N):
                px0, py0, px1, py1 = path[k, 0], path[k, 1], path[k + 1, 0], path[k + 1, 1]
                lp = np.sqrt((px1 - px0) ** 2 + (py1 - py0) ** 2)
                eps = tol * (lp * lq + lp + lq + 1.0)
                if (min(px0, px1) > max(qx0, qx1) + eps or min(qx0, qx1) > max(px0, px1) + eps
                        or min(py0, py1) > max(qy0, qy1) + eps or min(qy0, qy1) > max(py0, py1) + eps):
                    continue
                o1 = (px1 - px0) * (qy0 - py0) - (py1 - py0) * (qx0 - px0)
                o2 = (px1 - px0) * (qy1 - py0) - (py1 - py0) * (qx1 - px0)
                o3 = (qx1 - qx0) * (py0 - qy0) - (qy1 - qy0) * (px0 - qx0)
                o4 = (qx1 - qx0) * (py1 - qy0) - (qy1 - qy0) * (px1 - qx0)
                if o1 * o2 < 0.0 and o3 * o4 < 0.0:
                    meets[i] = True
                elif abs(o1) <= eps or abs(o2) <= eps or abs(o3) <= eps or abs(o4) <= eps:
                    undecided[i] = True
            if meets[i]:
                break
    return meets, undecided & ~meets


def path_crossings(poly: Polylines, path: np.ndarray, lines: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Which of the polylines `lines` (indices, default all) the polyline `path` (N, 2) meets. Returns
    (meets (L,) bool, undecided (L,) bool): undecided where a touch or a collinear overlap is within
    rounding (shapely decides those)."""
    lines = np.arange(len(poly)) if lines is None else np.asarray(lines, np.int64)
    p = drop_repeats(path)
    if len(p) == 1:
        p = np.vstack([p, p])
    if len(lines) == 0:
        return np.zeros(0, bool), np.zeros(0, bool)
    return _crossing_kernel(poly.a, poly.b, poly.first, lines, np.ascontiguousarray(p), INTERSECT_TOL)
