"""Motion head: K mode queries per agent interact with the other agents, then with the map, and regress
T_f future steps per mode (per-step displacements, accumulated) plus a score per mode.

Offsets are relative to each agent query's own predicted box centre; `motion` adds that centre so the
contract's trajectories are absolute positions in the t0 ego frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from vad.conventions import T_FUTURE
from vad.model.config import ModelConfig
from vad.model.interaction_layer import InteractionLayer
from vad.model.mlp import MLP
from vad.model.position_encoding import PointEncoding


@dataclass
class MotionOutput:
    offsets: Tensor  # (B, Q_a, K, T_f, 2) [m] relative to the agent's predicted centre
    mode_logits: Tensor  # (B, Q_a, K)
    features: Tensor  # (B, Q_a, K, D) mode features after interaction


class MotionHead(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.embed_dims
        self.k = cfg.num_modes
        self.mode_embed = nn.Embedding(cfg.num_modes, d)
        self.agent_pos = PointEncoding(d)
        self.map_pos = PointEncoding(d)
        self.agent_agent = nn.ModuleList(
            [InteractionLayer(d, cfg.num_heads, cfg.ffn_dims, cfg.dropout) for _ in range(cfg.motion_layers)]
        )
        self.agent_map = nn.ModuleList(
            [InteractionLayer(d, cfg.num_heads, cfg.ffn_dims, cfg.dropout) for _ in range(cfg.motion_layers)]
        )
        self.traj_branch = MLP(2 * d, d, T_FUTURE * 2)
        self.score_branch = MLP(2 * d, d, 1)

    def forward(
        self,
        agent_feats: Tensor,  # (B, Q_a, D)
        agent_xy: Tensor,  # (B, Q_a, 2) [m] predicted centres (detached)
        map_feats: Tensor,  # (B, Q_m, D)
        map_xy: Tensor,  # (B, Q_m, 2) [m] a representative point of each map instance (detached)
    ) -> MotionOutput:
        b, qa, d = agent_feats.shape
        a_pos = self.agent_pos(agent_xy)  # (B, Q_a, D)
        query = (agent_feats[:, :, None] + self.mode_embed.weight[None, None].to(agent_feats.dtype)).reshape(b, qa * self.k, d)
        q_pos = a_pos[:, :, None].expand(b, qa, self.k, d).reshape(b, qa * self.k, d)
        m_pos = self.map_pos(map_xy)
        for aa, am in zip(self.agent_agent, self.agent_map, strict=True):
            query = aa(query, q_pos, agent_feats, a_pos)
            query = am(query, q_pos, map_feats, m_pos)
        query = query.view(b, qa, self.k, d)
        fused = torch.cat([query, agent_feats[:, :, None].expand_as(query)], -1)  # (B, Q_a, K, 2D)
        steps = self.traj_branch(fused).view(b, qa, self.k, T_FUTURE, 2)
        return MotionOutput(offsets=steps.cumsum(3), mode_logits=self.score_branch(fused).squeeze(-1), features=query)

