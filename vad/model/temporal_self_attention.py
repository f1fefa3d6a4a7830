"""BEVFormer-style temporal self-attention: BEV queries attend to the aligned previous BEV and to themselves.

Offsets and weights are predicted from [previous BEV, query] and applied to both "frames" of the
queue; the two results are averaged. Where a sample has no previous BEV, the query itself stands in.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from vad.model.deformable_sampling import deformable_sample, split_heads


class TemporalSelfAttention(nn.Module):
    def __init__(self, dims: int, heads: int, points: int, dropout: float):
        super().__init__()
        self.heads, self.points, self.queue = heads, points, 2
        self.sampling_offsets = nn.Linear(2 * dims, self.queue * heads * points * 2)
        self.attention_weights = nn.Linear(2 * dims, self.queue * heads * points)
        self.value_proj = nn.Linear(dims, dims)
        self.output_proj = nn.Linear(dims, dims)
        self.dropout = nn.Dropout(dropout)
        nn.init.zeros_(self.sampling_offsets.weight)
        nn.init.uniform_(self.sampling_offsets.bias, -1.0, 1.0)
        nn.init.zeros_(self.attention_weights.weight)
        nn.init.zeros_(self.attention_weights.bias)

    def forward(
        self,
        query: Tensor,  # (B, Q, D), Q = H * W
        query_pos: Tensor,  # (B, Q, D)
        prev: Tensor | None,  # (B, Q, D) aligned previous BEV (flattened), or None
        prev_valid: Tensor | None,  # (B,) bool
        reference: Tensor,  # (Q, 2) cell centres in [0, 1], grid_sample order
        shape: tuple[int, int],  # (H, W)
    ) -> Tensor:  # (B, Q, D), residual included
        b, q, d = query.shape
        if prev is None:
            prev = query
        elif prev_valid is not None:
            prev = torch.where(prev_valid[:, None, None], prev, query)
        q_pos = query + query_pos
        both = torch.cat([prev, q_pos], -1)  # (B, Q, 2D)
        offsets = self.sampling_offsets(both).view(b, q, self.queue, self.heads, 1, self.points, 2)
        weights = self.attention_weights(both).view(b, q, self.queue, self.heads, self.points).softmax(-1)
        h, w = shape
        locations = reference.view(1, q, 1, 1, 1, 1, 2) + offsets / offsets.new_tensor([w, h])
        value = self.value_proj(torch.stack([prev, query], 1).view(b * self.queue, q, d))  # (B*2, Q, D)
        # fold the queue into the batch: (B*2, Q, heads, 1, P, 2)
        locations = locations.permute(0, 2, 1, 3, 4, 5, 6).reshape(b * self.queue, q, self.heads, 1, self.points, 2)
        weights = weights.permute(0, 2, 1, 3, 4).reshape(b * self.queue, q, self.heads, 1, self.points)
        out = deformable_sample(split_heads(value, [shape], self.heads), locations, weights)
        out = out.view(b, self.queue, q, d).mean(1)
        return query + self.dropout(self.output_proj(out))
