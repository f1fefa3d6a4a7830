"""Polyline resampling (safety.map_resample) equals numpy's linspace / interp per polyline."""

import numpy as np

from safety.map_resample import resample


def _reference(points: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-9
    seg, length = seg[keep], length[keep]
    pts = np.vstack([points[:1], points[1:][keep]])
    s = np.concatenate([[0.0], np.cumsum(length)])
    q = np.linspace(0.0, s[-1], max(int(np.ceil(s[-1] / spacing)), 1) + 1)
    out = np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], 1)
    idx = np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(seg) - 1)
    return out, seg[idx] / length[idx, None]


def test_resampled_points_and_tangents_equal_numpy():
    rng = np.random.default_rng(0)
    lines = [np.cumsum(rng.normal(0.0, 2.0, (int(rng.integers(2, 15)), 2)), 0) for _ in range(30)]
    lines[3] = np.repeat(lines[3], 2, axis=0)  # repeated points: zero-length segments are dropped
    lines[4] = np.array([[0.0, 0.0], [0.2, 0.0]])  # shorter than the spacing: its two ends
    lines[5] = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # a vertex exactly on a sample
    q, t, line = resample(lines, 0.5)
    assert np.array_equal(np.unique(line), np.arange(30)) and (np.diff(line) >= 0).all()
    for i, p in enumerate(lines):
        ref_q, ref_t = _reference(p, 0.5)
        assert np.array_equal(q[line == i], ref_q)
        assert np.array_equal(t[line == i], ref_t)
    assert len(q[line == 4]) == 2 and np.allclose(q[line == 5][:, 0], [0.0, 0.5, 1.0, 1.5, 2.0])
    spacing = np.linalg.norm(np.diff(q, axis=0), axis=1)[np.diff(line) == 0]
    assert spacing.max() <= 0.5 + 1e-9  # never sparser than asked (straight chords of the polyline)
    assert resample([], 0.5)[0].shape == (0, 2)
