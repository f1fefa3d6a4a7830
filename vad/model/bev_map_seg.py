"""Auxiliary BEV map segmentation (`model.map_seg_aux`): per map class, does a polyline pass through a cell.

Not in the paper. A 3x3 + 1x1 convolution on the BEV gives one logit per map class and cell, supervised
densely (vad.losses.map_seg_loss) so that the BEV encoder learns where the lane lines, crossings and road
edges are from every cell, not only through the few Hungarian matches of the map queries. The map head
itself is unchanged and does not read it; only the encoder shares its gradient.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from vad.conventions import MAP_CLASS_NAMES


class BEVMapSegmentation(nn.Module):
    def __init__(self, dims: int, bev_shape: tuple[int, int]):
        super().__init__()
        self.bev_shape = bev_shape
        self.head = nn.Sequential(nn.Conv2d(dims, dims, 3, padding=1), nn.ReLU(inplace=True),
                                  nn.Conv2d(dims, len(MAP_CLASS_NAMES), 1))
        prior = 0.01
        nn.init.constant_(self.head[-1].bias, -torch.log(torch.tensor((1 - prior) / prior)).item())

    def forward(self, bev: Tensor) -> Tensor:
        """bev (B, H*W, D) -> (B, 3, H, W) logits (vad.conventions.MapClass order)."""
        b, _, d = bev.shape
        h, w = self.bev_shape
        return self.head(bev.transpose(1, 2).reshape(b, d, h, w))
