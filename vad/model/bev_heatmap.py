"""Agent query proposals from a dense BEV heatmap (`model.agent_query_init = "heatmap"`).

Not in the paper (its agent queries are learned embeddings, DETR's): a small convolutional head scores every
BEV cell per detection class, and the K best local peaks seed the agent queries, each at its cell centre
with that cell's BEV feature plus a class embedding as its content (the query initialisation of TransFusion
and CenterPoint's heatmap head). The heatmap is supervised densely (vad.losses.heatmap_loss), one target per
cell rather than one Hungarian match per query, which is what lets the detector learn from scratch in a few
thousand steps; the decoder then refines the proposals as before. The peak selection carries no gradient.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from vad.model.dense_bev_head import DenseBEVHead
from vad.model.position_encoding import sine_embed


@dataclass
class Proposals:
    reference: Tensor  # (B, K, 2) normalised (x, y) of the peak cells' centres, in [0, 1]
    content: Tensor  # (B, K, D) BEV feature at the peak + class embedding
    position: Tensor  # (B, K, D) position embedding of the peak
    heatmap: Tensor  # (B, C, H, W) logits, for the dense loss


class HeatmapProposals(nn.Module):
    def __init__(self, dims: int, num_classes: int, num_queries: int, bev_shape: tuple[int, int]):
        super().__init__()
        self.k = num_queries
        self.bev_shape = bev_shape
        self.head = DenseBEVHead(dims, num_classes, bev_shape)
        self.class_embed = nn.Embedding(num_classes, dims)
        self.position = nn.Sequential(nn.Linear(dims, dims), nn.ReLU(inplace=True), nn.Linear(dims, dims))
        self.dims = dims

    def forward(self, bev: Tensor) -> Proposals:  # bev (B, H*W, D)
        d = bev.shape[-1]
        h, w = self.bev_shape
        logits = self.head(bev)  # (B, C, H, W)
        with torch.no_grad():
            score = logits.detach().float().sigmoid()
            peaks = score * (F.max_pool2d(score, 3, stride=1, padding=1) == score)  # local maxima only
            k = min(self.k, peaks[0].numel())
            top = peaks.flatten(1).topk(k, dim=1).indices  # (B, K) over C * H * W
            cls, cell = top // (h * w), top % (h * w)
            row, col = cell // w, cell % w
            uv = torch.stack([(row.float() + 0.5) / h, (col.float() + 0.5) / w], -1)  # (B, K, 2) normalised
        feat = bev.gather(1, cell[..., None].expand(-1, -1, d))  # (B, K, D)
        content = feat + self.class_embed(cls).to(feat.dtype)
        position = self.position(sine_embed(uv, self.dims).to(feat.dtype))
        if k < self.k:  # a BEV smaller than the query count: repeat the last proposal
            pad = self.k - k
            content, position = (torch.cat([x, x[:, -1:].expand(-1, pad, -1)], 1) for x in (content, position))
            uv = torch.cat([uv, uv[:, -1:].expand(-1, pad, -1)], 1)
        return Proposals(reference=uv.to(bev.dtype), content=content, position=position, heatmap=logits)
