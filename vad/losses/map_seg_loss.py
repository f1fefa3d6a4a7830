"""Loss of the auxiliary BEV map segmentation (model.map_seg_aux: a vad.model.dense_bev_head in the map head):
sigmoid focal per cell and class.

Target: a cell is positive for a map class where a ground-truth polyline of that class passes within
`loss.map_seg_radius` of the cell centre (its outline for a crossing). The focal loss is summed over cells
and divided by the number of positive cells (across processes, vad.losses.normalizer).
"""

from __future__ import annotations

import torch
from torch import Tensor

from vad.losses.focal import focal_loss_sum
from vad.losses.normalizer import global_count
from vad.model.bev_grid import cell_centers


def map_seg_targets(points: Tensor, labels: Tensor, mask: Tensor, shape: tuple[int, int, int], radius: float
                    ) -> Tensor:
    """(B, C, H, W) 0/1 targets from polylines (B, M, P, 2) [m], labels (B, M), mask (B, M); shape (C, H, W)."""
    c, h, w = shape
    centres = cell_centers(h, w, points.device).reshape(1, 1, h * w, 1, 2)  # (1, 1, HW, 1, 2)
    a = points[:, :, None, :-1].float()  # (B, M, 1, P-1, 2) segment starts
    e = points[:, :, None, 1:].float() - a
    rel = centres - a
    t = ((rel * e).sum(-1) / (e * e).sum(-1).clamp_min(1e-9)).clamp(0.0, 1.0)
    dist = (rel - t[..., None] * e).norm(dim=-1).min(-1).values  # (B, M, HW)
    near = (dist <= radius) & mask[..., None]
    target = torch.zeros(points.shape[0], c, h * w, device=points.device)
    index = labels.clamp(0, c - 1)[..., None].expand(-1, -1, h * w)
    target = target.scatter_reduce(1, index, near.float(), reduce="amax", include_self=True)
    return target.reshape(-1, c, h, w)


def map_seg_loss(logits: Tensor, points: Tensor, labels: Tensor, mask: Tensor, radius: float, alpha: float,
                 gamma: float) -> Tensor:
    """Sigmoid focal loss of logits (B, C, H, W) against the rasterised polylines, per positive cell."""
    target = map_seg_targets(points, labels, mask, tuple(logits.shape[1:]), radius)
    return focal_loss_sum(logits.float(), target, alpha, gamma) / global_count(target.sum())
