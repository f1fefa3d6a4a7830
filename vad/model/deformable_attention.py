"""Multi-scale deformable attention module (offsets and weights predicted from the query).

Reference points come in groups of anchors (e.g. the heights of a BEV pillar projected into a camera):
the `points` sampling points of each head and level are split evenly over the `anchors`.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from vad.model.deformable_sampling import deformable_sample, level_normalizer, split_heads


class DeformableAttention(nn.Module):
    def __init__(self, dims: int, heads: int, levels: int, points: int, anchors: int = 1, project_output: bool = True):
        super().__init__()
        if points % anchors:
            raise ValueError(f"DeformableAttention: points = {points} is not a multiple of anchors = {anchors}")
        self.heads, self.levels, self.points, self.anchors = heads, levels, points, anchors
        self.sampling_offsets = nn.Linear(dims, heads * levels * points * 2)
        self.attention_weights = nn.Linear(dims, heads * levels * points)
        self.value_proj = nn.Linear(dims, dims)
        self.output_proj = nn.Linear(dims, dims) if project_output else nn.Identity()
        self._reset_parameters()

    def _reset_parameters(self) -> None:
        # offsets start on a ring of directions per head, growing with the point index (Deformable DETR's init)
        nn.init.zeros_(self.sampling_offsets.weight)
        theta = torch.arange(self.heads, dtype=torch.float32) * (2.0 * math.pi / self.heads)
        ring = torch.stack([theta.cos(), theta.sin()], -1)
        ring = ring / ring.abs().max(-1, keepdim=True)[0]
        bias = ring.view(self.heads, 1, 1, 2).repeat(1, self.levels, self.points, 1)
        per_anchor = self.points // self.anchors
        scale = (torch.arange(self.points) % per_anchor + 1).float().view(1, 1, -1, 1)
        self.sampling_offsets.bias.data.copy_((bias * scale).flatten())
        nn.init.zeros_(self.attention_weights.weight)
        nn.init.zeros_(self.attention_weights.bias)
        for lin in (self.value_proj, self.output_proj):
            if isinstance(lin, nn.Linear):
                nn.init.xavier_uniform_(lin.weight)
                nn.init.zeros_(lin.bias)

    def forward(
        self,
        query: Tensor,  # (B, Q, D) with its positional encoding already added
        reference: Tensor,  # (B, Q, anchors, 2) in [0, 1], grid_sample order (column, row)
        value: Tensor,  # (B, S, D) all levels flattened
        shapes: list[tuple[int, int]],  # (H_l, W_l) per level
    ) -> Tensor:  # (B, Q, D)
        b, q, _ = query.shape
        if len(shapes) != self.levels:
            raise ValueError(f"DeformableAttention: built for {self.levels} levels, given {len(shapes)}")
        value = self.value_proj(value)
        offsets = self.sampling_offsets(query).view(b, q, self.heads, self.levels, self.points, 2)
        weights = self.attention_weights(query).view(b, q, self.heads, self.levels * self.points)
        weights = weights.softmax(-1).view(b, q, self.heads, self.levels, self.points)
        norm = level_normalizer(shapes, query.device, offsets.dtype)  # (L, 2)
        per_anchor = self.points // self.anchors
        ref = reference[:, :, None, None, :, None, :]  # (B, Q, 1, 1, anchors, 1, 2)
        offsets = offsets.view(b, q, self.heads, self.levels, self.anchors, per_anchor, 2)
        locations = ref + offsets / norm[None, None, None, :, None, None, :]
        locations = locations.view(b, q, self.heads, self.levels, self.points, 2)
        out = deformable_sample(split_heads(value, shapes, self.heads), locations, weights)
        return self.output_proj(out)
