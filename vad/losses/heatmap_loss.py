"""Dense loss of the agent-proposal heatmap (vad.model.bev_heatmap): CenterNet's penalty-reduced focal loss.

Target: per detection class, a Gaussian of `loss.heatmap_sigma` cells around the BEV cell that holds each
ground-truth agent's centre (1 at that cell; the maximum where two overlap). Loss per cell:
-(1 - p)^2 log p at a centre cell, -(1 - y)^4 p^2 log(1 - p) elsewhere (y the target), summed and divided by
the number of centres (across processes, vad.losses.normalizer).
"""

from __future__ import annotations

import torch
from torch import Tensor

from vad.conventions import Box
from vad.losses.normalizer import global_count
from vad.model.bev_grid import normalize_xy


def heatmap_targets(boxes: Tensor, labels: Tensor, mask: Tensor, shape: tuple[int, int, int], sigma: float
                    ) -> Tensor:
    """(B, C, H, W) Gaussian targets from boxes (B, A, 9) [m, t0 ego frame], labels (B, A), mask (B, A);
    `shape` = (C, H, W); agents outside the BEV range are left out."""
    c, h, w = shape
    b = boxes.shape[0]
    uv = normalize_xy(boxes[..., [Box.X, Box.Y]])  # (B, A, 2) in [0, 1] over the perception range
    row, col = torch.floor(uv[..., 0] * h).long(), torch.floor(uv[..., 1] * w).long()
    keep = mask & (row >= 0) & (row < h) & (col >= 0) & (col < w)
    rr = torch.arange(h, device=boxes.device).view(1, 1, h, 1)
    cc = torch.arange(w, device=boxes.device).view(1, 1, 1, w)
    d2 = (rr - row[..., None, None]) ** 2 + (cc - col[..., None, None]) ** 2  # (B, A, H, W)
    g = torch.exp(-d2.float() / (2.0 * sigma**2)) * keep[..., None, None]
    target = torch.zeros(b, c, h, w, device=boxes.device)
    index = labels.clamp(0, c - 1)[..., None, None].expand(-1, -1, h, w)
    return target.scatter_reduce(1, index, g, reduce="amax", include_self=True)


def heatmap_loss(logits: Tensor, boxes: Tensor, labels: Tensor, mask: Tensor, sigma: float) -> Tensor:
    """Penalty-reduced focal loss of heatmap logits (B, C, H, W) against the agents' Gaussian targets."""
    target = heatmap_targets(boxes, labels, mask, tuple(logits.shape[1:]), sigma)
    logits = logits.float()
    p = logits.sigmoid().clamp(1e-4, 1 - 1e-4)
    log_p = torch.nn.functional.logsigmoid(logits)
    log_1mp = torch.nn.functional.logsigmoid(-logits)
    centre = target >= 1.0 - 1e-6
    pos = -((1 - p) ** 2) * log_p * centre
    neg = -((1 - target) ** 4) * p**2 * log_1mp * (~centre)
    return (pos.sum() + neg.sum()) / global_count(centre.sum())
