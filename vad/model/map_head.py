"""Map head: MapTR-style hierarchical queries (instance query + point query) decoded on the BEV.

Q_m instances x P points = Q_m * P decoder queries with self-attention over all of them; each layer refines
every point in inverse-sigmoid space and classifies each instance from the mean of its point features.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from vad.conventions import MAP_CLASS_NAMES
from vad.model.bev_grid import denormalize_xy, inverse_sigmoid, to_grid
from vad.model.config import ModelConfig
from vad.model.decoder_layer import BEVDecoderLayer
from vad.model.dense_bev_head import DenseBEVHead
from vad.model.mlp import MLP


@dataclass
class MapOutput:
    features: Tensor  # (B, Q_m, D) last-layer instance features (mean over points)
    class_logits: list[Tensor]  # per layer (B, Q_m, 3)
    points: list[Tensor]  # per layer (B, Q_m, P, 2) [m]
    segmentation: Tensor | None = None  # (B, 3, H, W) auxiliary BEV map logits (model.map_seg_aux), else None


class MapHead(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.embed_dims
        self.bev_shape = tuple(cfg.bev_size)
        self.num_queries, self.num_points = cfg.num_map_queries, cfg.map_points
        self.instance_embed = nn.Embedding(cfg.num_map_queries, 2 * d)
        self.point_embed = nn.Embedding(cfg.map_points, 2 * d)
        self.reference = nn.Linear(d, 2)
        # auxiliary dense map segmentation of the BEV (vad.losses.map_seg_loss); the queries do not read it
        self.segmentation = DenseBEVHead(d, len(MAP_CLASS_NAMES), self.bev_shape) if cfg.map_seg_aux else None
        self.layers = nn.ModuleList([BEVDecoderLayer(cfg) for _ in range(cfg.decoder_layers)])
        self.cls_branches = nn.ModuleList([MLP(d, d, len(MAP_CLASS_NAMES)) for _ in self.layers])
        self.reg_branches = nn.ModuleList([MLP(d, d, 2) for _ in self.layers])
        prior = 0.01
        for branch in self.cls_branches:
            nn.init.constant_(branch[-1].bias, -torch.log(torch.tensor((1 - prior) / prior)).item())

    def forward(self, bev: Tensor) -> MapOutput:  # bev (B, H*W, D)
        b = bev.shape[0]
        qm, p = self.num_queries, self.num_points
        hier = (self.instance_embed.weight[:, None] + self.point_embed.weight[None]).view(qm * p, -1).to(bev.dtype)
        pos, tgt = hier.chunk(2, -1)
        pos, tgt = pos[None].expand(b, -1, -1), tgt[None].expand(b, -1, -1)
        ref = self.reference(pos).sigmoid()  # (B, Qm*P, 2) normalised (x, y)
        logits, points = [], []
        for layer, cls_branch, reg_branch in zip(self.layers, self.cls_branches, self.reg_branches, strict=True):
            tgt = layer(tgt, pos, to_grid(ref), bev, self.bev_shape)
            new_ref = (inverse_sigmoid(ref) + reg_branch(tgt)).sigmoid()
            points.append(denormalize_xy(new_ref).view(b, qm, p, 2))
            logits.append(cls_branch(tgt.view(b, qm, p, -1).mean(2)))
            ref = new_ref.detach()
        seg = self.segmentation(bev) if self.segmentation is not None else None
        return MapOutput(features=tgt.view(b, qm, p, -1).mean(2), class_logits=logits, points=points,
                         segmentation=seg)
