"""Query-to-token interaction: cross-attention (with separate query and key position encodings) + FFN,
post-norm. Used by the motion head (agent-agent, agent-map) and the planning head (ego-agent, ego-map)."""

from __future__ import annotations

from torch import Tensor, nn

from vad.model.ffn import FFN


class InteractionLayer(nn.Module):
    def __init__(self, dims: int, heads: int, ffn_dims: int, dropout: float):
        super().__init__()
        self.attn = nn.MultiheadAttention(dims, heads, dropout=dropout, batch_first=True)
        self.norm1 = nn.LayerNorm(dims)
        self.ffn = FFN(dims, ffn_dims, dropout)
        self.norm2 = nn.LayerNorm(dims)

    def forward(
        self,
        query: Tensor,  # (B, Q, D)
        query_pos: Tensor,  # (B, Q, D)
        tokens: Tensor,  # (B, S, D)
        token_pos: Tensor,  # (B, S, D)
        token_mask: Tensor | None = None,  # (B, S) bool, True = ignore
    ) -> Tensor:
        if token_mask is not None:  # a row that would ignore every token attends to all of them instead
            token_mask = token_mask & ~token_mask.all(-1, keepdim=True)
        out = self.attn(query + query_pos, tokens + token_pos, tokens, key_padding_mask=token_mask, need_weights=False)[0]
        return self.norm2(self.ffn(self.norm1(query + out)))
