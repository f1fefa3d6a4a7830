"""Agent head: DETR-style queries decoded on the BEV with deformable attention and iterative box refinement.

The queries are the paper's learned embeddings, or (`model.agent_query_init = "heatmap"`) proposals at the
peaks of a dense BEV heatmap (vad.model.bev_heatmap). Each layer predicts class logits and a box code
(vad.model.box_code); the box centre is refined in inverse-sigmoid space around the layer's reference point,
which then moves there (detached) for the next layer. Every layer's outputs are kept for deep supervision.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from vad.conventions import DETECTION_CLASSES
from vad.model.bev_grid import denormalize_xy, inverse_sigmoid, to_grid
from vad.model.bev_heatmap import HeatmapProposals
from vad.model.box_code import CODE_DIM, Code, decode_boxes
from vad.model.config import ModelConfig
from vad.model.decoder_layer import BEVDecoderLayer
from vad.model.mlp import MLP


@dataclass
class AgentOutput:
    features: Tensor  # (B, Q_a, D) last-layer query features
    class_logits: list[Tensor]  # per layer (B, Q_a, 10)
    codes: list[Tensor]  # per layer (B, Q_a, 10) box code, x/y in metres
    boxes: Tensor  # (B, Q_a, 9) last layer, decoded
    heatmap: Tensor | None = None  # (B, 10, H, W) proposal logits (agent_query_init = "heatmap"), else None


class AgentHead(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.embed_dims
        self.bev_shape = tuple(cfg.bev_size)
        self.proposals = None
        if cfg.agent_query_init == "heatmap":  # queries seeded at the BEV heatmap's peaks (vad.model.bev_heatmap)
            self.proposals = HeatmapProposals(d, len(DETECTION_CLASSES), cfg.num_agent_queries, self.bev_shape)
        else:  # the paper's learned queries
            self.query_embed = nn.Embedding(cfg.num_agent_queries, 2 * d)  # (content, position)
            self.reference = nn.Linear(d, 2)
        self.layers = nn.ModuleList([BEVDecoderLayer(cfg) for _ in range(cfg.decoder_layers)])
        self.cls_branches = nn.ModuleList([MLP(d, d, len(DETECTION_CLASSES)) for _ in self.layers])
        self.reg_branches = nn.ModuleList([MLP(d, d, CODE_DIM) for _ in self.layers])
        prior = 0.01  # focal-loss prior on the class bias
        for branch in self.cls_branches:
            nn.init.constant_(branch[-1].bias, -torch.log(torch.tensor((1 - prior) / prior)).item())

    def forward(self, bev: Tensor) -> AgentOutput:  # bev (B, H*W, D)
        b = bev.shape[0]
        heatmap = None
        if self.proposals is not None:
            prop = self.proposals(bev)
            tgt, pos, ref, heatmap = prop.content, prop.position, prop.reference, prop.heatmap
        else:
            pos, tgt = self.query_embed.weight.to(bev.dtype).chunk(2, -1)
            pos, tgt = pos[None].expand(b, -1, -1), tgt[None].expand(b, -1, -1)
            ref = self.reference(pos).sigmoid()  # (B, Q, 2) normalised (x, y)
        logits, codes = [], []
        for layer, cls_branch, reg_branch in zip(self.layers, self.cls_branches, self.reg_branches, strict=True):
            tgt = layer(tgt, pos, to_grid(ref), bev, self.bev_shape)
            delta = reg_branch(tgt)  # (B, Q, 10)
            new_ref = (inverse_sigmoid(ref) + delta[..., : Code.Y + 1]).sigmoid()
            xy = denormalize_xy(new_ref)
            codes.append(torch.cat([xy, delta[..., Code.Z :]], -1))
            logits.append(cls_branch(tgt))
            ref = new_ref.detach()
        return AgentOutput(features=tgt, class_logits=logits, codes=codes, boxes=decode_boxes(codes[-1]),
                           heatmap=heatmap)
