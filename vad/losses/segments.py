"""Distances from points to polyline segments, for the planning constraints (batched torch)."""

from __future__ import annotations

from torch import Tensor


def point_segment_distance(points: Tensor, seg_start: Tensor, seg_end: Tensor) -> Tensor:
    """points (B, T, 2), segments (B, S, 2) each end -> (B, T, S) [m] Euclidean distance to each segment."""
    d = (seg_end - seg_start)[:, None]  # (B, 1, S, 2)
    rel = points[:, :, None] - seg_start[:, None]  # (B, T, S, 2)
    length2 = (d * d).sum(-1).clamp(min=1e-12)
    t = ((rel * d).sum(-1) / length2).clamp(0.0, 1.0)
    closest = seg_start[:, None] + t[..., None] * d
    return (points[:, :, None] - closest).square().sum(-1).clamp(min=1e-12).sqrt()


def polyline_segments(points: Tensor) -> tuple[Tensor, Tensor]:
    """(B, M, P, 2) polylines -> segment starts and ends, each (B, M * (P - 1), 2)."""
    b, m, p, _ = points.shape
    return points[:, :, :-1].reshape(b, m * (p - 1), 2), points[:, :, 1:].reshape(b, m * (p - 1), 2)
