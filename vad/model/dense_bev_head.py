"""A dense per-cell head on the BEV: 3x3 conv, ReLU, 1x1 conv to one logit per class and cell.

Used for the agent-proposal heatmap (vad.model.bev_heatmap) and the auxiliary map segmentation of the map
head (`model.map_seg_aux`; vad.losses.map_seg_loss): both are not in the paper and give the BEV encoder a
dense signal on every cell. The last bias starts at the focal-loss prior (0.01), as the paper's class
branches do.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

PRIOR = 0.01  # initial probability of every logit


class DenseBEVHead(nn.Module):
    def __init__(self, dims: int, classes: int, bev_shape: tuple[int, int]):
        super().__init__()
        self.bev_shape = bev_shape
        self.head = nn.Sequential(nn.Conv2d(dims, dims, 3, padding=1), nn.ReLU(inplace=True),
                                  nn.Conv2d(dims, classes, 1))
        nn.init.constant_(self.head[-1].bias, -torch.log(torch.tensor((1 - PRIOR) / PRIOR)).item())

    def forward(self, bev: Tensor) -> Tensor:
        """bev (B, H*W, D) tokens -> (B, classes, H, W) logits."""
        b, _, d = bev.shape
        h, w = self.bev_shape
        return self.head(bev.transpose(1, 2).reshape(b, d, h, w))
