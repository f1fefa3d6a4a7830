"""Sigmoid focal loss (torchvision's) and the matching cost derived from it (Deformable DETR's form)."""

from __future__ import annotations

import torch
from torch import Tensor
from torchvision.ops import sigmoid_focal_loss


def focal_loss_sum(logits: Tensor, targets: Tensor, alpha: float, gamma: float) -> Tensor:
    """Summed sigmoid focal loss; logits and 0/1 targets of the same shape."""
    return sigmoid_focal_loss(logits, targets.to(logits.dtype), alpha=alpha, gamma=gamma, reduction="sum")


def focal_cost(logits: Tensor, labels: Tensor, alpha: float, gamma: float) -> Tensor:
    """(Q, C) logits, (G,) labels -> (Q, G) cost of assigning query q to ground truth g."""
    p = logits.float().sigmoid()
    eps = 1e-8
    neg = (1 - alpha) * p.pow(gamma) * -(1 - p + eps).log()
    pos = alpha * (1 - p).pow(gamma) * -(p + eps).log()
    return (pos - neg)[:, labels]


def one_hot_targets(shape: tuple[int, ...], index: tuple[Tensor, ...], device: torch.device) -> Tensor:
    """A zero tensor of `shape` with ones at `index` (advanced indexing tuple)."""
    t = torch.zeros(shape, device=device)
    t[index] = 1.0
    return t
