"""Polylines resampled at a fixed spacing, all of a scene's at once (compiled; safety.prepare uses it).

Each polyline, its zero-length segments dropped, gets n + 1 evenly spaced points by arc length (n =
ceil(length / spacing), at least 1, both ends kept) and the unit direction of the segment each point lies
on; the arithmetic is numpy's (np.linspace, np.interp), one loop instead of a dozen calls per polyline.
"""

from __future__ import annotations

import numpy as np
from numba import njit

DROP = 1e-9  # [m] segments no longer than this are dropped


@njit(cache=True)
def _resample_kernel(points, starts, spacing):  # pragma: no cover (compiled)
    L = len(starts) - 1
    # the output size first: per polyline its kept length
    total = np.zeros(L)
    for i in range(L):
        for j in range(starts[i], starts[i + 1] - 1):
            dx, dy = points[j + 1, 0] - points[j, 0], points[j + 1, 1] - points[j, 1]
            n = np.sqrt(dx * dx + dy * dy)
            if n > DROP:
                total[i] += n
    counts = np.empty(L, np.int64)
    for i in range(L):
        counts[i] = max(int(np.ceil(total[i] / spacing)), 1) + 1
    N = counts.sum()
    out = np.empty((N, 2))
    tangent = np.empty((N, 2))
    line = np.empty(N, np.int64)
    k = 0
    for i in range(L):
        m = starts[i + 1] - starts[i]
        xs = np.empty(m)  # the kept points (the first, then each kept segment's end) and their arc lengths
        ys = np.empty(m)
        s = np.empty(m)
        tx = np.empty(m)
        ty = np.empty(m)
        xs[0], ys[0], s[0] = points[starts[i], 0], points[starts[i], 1], 0.0
        kept = 0
        for j in range(starts[i], starts[i + 1] - 1):
            dx, dy = points[j + 1, 0] - points[j, 0], points[j + 1, 1] - points[j, 1]
            n = np.sqrt(dx * dx + dy * dy)
            if n > DROP:
                tx[kept], ty[kept] = dx / n, dy / n
                kept += 1
                xs[kept], ys[kept], s[kept] = points[j + 1, 0], points[j + 1, 1], s[kept - 1] + n
        c = counts[i]
        step = s[kept] / (c - 1)
        j = 0
        for q_i in range(c):
            q = s[kept] if q_i == c - 1 else q_i * step
            while j < kept and s[j + 1] <= q:  # the last kept point at or before q
                j += 1
            if j == kept:
                out[k, 0], out[k, 1] = xs[kept], ys[kept]
            elif s[j] == q:
                out[k, 0], out[k, 1] = xs[j], ys[j]
            else:
                out[k, 0] = (xs[j + 1] - xs[j]) / (s[j + 1] - s[j]) * (q - s[j]) + xs[j]
                out[k, 1] = (ys[j + 1] - ys[j]) / (s[j + 1] - s[j]) * (q - s[j]) + ys[j]
            if kept == 0:  # every segment dropped (input validation rules this out): a point, heading +x
                tangent[k, 0], tangent[k, 1] = 1.0, 0.0
            else:
                seg = min(j, kept - 1)
                tangent[k, 0], tangent[k, 1] = tx[seg], ty[seg]
            line[k] = i
            k += 1
    return out, tangent, line


def resample(points: list[np.ndarray], spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (N, 2) [m], unit tangents (N, 2) and polyline index (N,) of the polylines `points` (each
    (N_i, 2), with at least one segment longer than DROP) resampled every `spacing` [m] or closer."""
    if not points:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64)
    arrs = [np.asarray(p, np.float64).reshape(-1, 2) for p in points]
    starts = np.concatenate([[0], np.cumsum([len(p) for p in arrs])]).astype(np.int64)
    return _resample_kernel(np.concatenate(arrs), starts, float(spacing))
