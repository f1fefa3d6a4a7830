"""One DETR-style decoder layer on the BEV: self-attention, deformable cross-attention to the BEV at each
query's reference point, feed-forward; post-norm (as the code base's detection and map decoders)."""

from __future__ import annotations

from torch import Tensor, nn

from vad.model.config import ModelConfig
from vad.model.deformable_attention import DeformableAttention
from vad.model.ffn import FFN


class BEVDecoderLayer(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.embed_dims
        self.self_attn = nn.MultiheadAttention(d, cfg.num_heads, dropout=cfg.dropout, batch_first=True)
        self.norm1 = nn.LayerNorm(d)
        self.cross_attn = DeformableAttention(d, cfg.num_heads, 1, cfg.decoder_points)
        self.dropout = nn.Dropout(cfg.dropout)
        self.norm2 = nn.LayerNorm(d)
        self.ffn = FFN(d, cfg.ffn_dims, cfg.dropout)
        self.norm3 = nn.LayerNorm(d)

    def forward(
        self,
        tgt: Tensor,  # (B, Q, D)
        pos: Tensor,  # (B, Q, D)
        reference: Tensor,  # (B, Q, 2) in [0, 1], grid_sample order (column = y, row = x)
        bev: Tensor,  # (B, H*W, D) flattened BEV
        bev_shape: tuple[int, int],
    ) -> Tensor:
        qk = tgt + pos
        tgt = self.norm1(tgt + self.self_attn(qk, qk, tgt, need_weights=False)[0])
        attended = self.cross_attn(tgt + pos, reference[:, :, None], bev, [bev_shape])
        tgt = self.norm2(tgt + self.dropout(attended))
        return self.norm3(self.ffn(tgt))
