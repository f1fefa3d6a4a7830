"""Multi-scale deformable attention sampling in pure PyTorch (`grid_sample`, no compiled ops).

Given per-level value maps and, for each query, head, level and point, a sampling location and an
attention weight, returns the weighted sum of bilinearly sampled values (Deformable DETR's core).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def deformable_sample(
    values: list[Tensor],  # per level l: (B * heads, C_head, H_l, W_l)
    locations: Tensor,  # (B, Q, heads, L, P, 2) in [0, 1], grid_sample order (column, row)
    weights: Tensor,  # (B, Q, heads, L, P), softmax-normalised over (L, P)
) -> Tensor:  # (B, Q, heads * C_head)
    b, q, heads, levels, points, _ = locations.shape
    if len(values) != levels:
        raise ValueError(f"deformable_sample: {len(values)} value levels but locations have {levels}")
    grids = 2.0 * locations - 1.0
    out = None
    for lvl, value in enumerate(values):
        grid = grids[:, :, :, lvl].permute(0, 2, 1, 3, 4).reshape(b * heads, q, points, 2)
        sampled = F.grid_sample(value, grid.to(value.dtype), mode="bilinear", padding_mode="zeros", align_corners=False)
        # sampled: (B * heads, C_head, Q, P)
        w = weights[:, :, :, lvl].permute(0, 2, 1, 3).reshape(b * heads, 1, q, points).to(sampled.dtype)
        term = (sampled * w).sum(-1)  # (B * heads, C_head, Q)
        out = term if out is None else out + term
    c_head = out.shape[1]
    return out.view(b, heads, c_head, q).permute(0, 3, 1, 2).reshape(b, q, heads * c_head)


def split_heads(value: Tensor, shapes: list[tuple[int, int]], heads: int) -> list[Tensor]:
    """(B, S, D) flattened multi-level value -> per level (B * heads, D / heads, H_l, W_l)."""
    b, s, d = value.shape
    if s != sum(h * w for h, w in shapes):
        raise ValueError(f"split_heads: value has {s} positions but shapes {shapes} hold {sum(h * w for h, w in shapes)}")
    out = []
    start = 0
    for h, w in shapes:
        part = value[:, start : start + h * w]  # (B, H*W, D)
        start += h * w
        out.append(part.view(b, h * w, heads, d // heads).permute(0, 2, 3, 1).reshape(b * heads, d // heads, h, w))
    return out


def level_normalizer(shapes: list[tuple[int, int]], device: torch.device, dtype: torch.dtype) -> Tensor:
    """(L, 2) the (W_l, H_l) of each level, to turn pixel offsets into [0, 1] offsets."""
    return torch.tensor([[w, h] for h, w in shapes], device=device, dtype=dtype)
