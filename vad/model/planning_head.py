"""Planning head: a learned ego query attends to the agents (position encoding PE1), then to the map
(PE2), and an MLP turns it into one T_f-step plan per driving command (per-step displacements,
accumulated into absolute rear-axle positions in the t0 ego frame). Ego status is an optional input; with a
`plan_prior` (vad.model.kinematic_prior) the MLP's displacements are a residual on that kinematic plan.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from vad.conventions import EGO_STATUS_DIM, T_FUTURE, Command
from vad.model.config import ModelConfig
from vad.model.interaction_layer import InteractionLayer
from vad.model.kinematic_prior import prior_plan
from vad.model.mlp import MLP
from vad.model.position_encoding import PointEncoding


class PlanningHead(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.embed_dims
        self.use_ego_status = cfg.use_ego_status
        self.prior = cfg.plan_prior  # ModelConfig checks that a prior has the ego status
        self.ego_query = nn.Embedding(1, d)
        self.pe_ego = PointEncoding(d)
        self.pe1 = PointEncoding(d)  # agents
        self.pe2 = PointEncoding(d)  # map
        self.ego_agent = nn.ModuleList(
            [InteractionLayer(d, cfg.num_heads, cfg.ffn_dims, cfg.dropout) for _ in range(cfg.planning_layers)]
        )
        self.ego_map = nn.ModuleList(
            [InteractionLayer(d, cfg.num_heads, cfg.ffn_dims, cfg.dropout) for _ in range(cfg.planning_layers)]
        )
        status = EGO_STATUS_DIM if cfg.use_ego_status else 0
        self.plan_branch = MLP(2 * d + status, d, len(Command) * T_FUTURE * 2)
        if self.prior != "none":  # an untrained head plans exactly the prior; training learns the residual
            nn.init.zeros_(self.plan_branch[-1].weight)
            nn.init.zeros_(self.plan_branch[-1].bias)

    def forward(
        self,
        agent_feats: Tensor,  # (B, Q_a, D) agent queries with their motion context
        agent_xy: Tensor,  # (B, Q_a, 2) [m]
        map_feats: Tensor,  # (B, Q_m, D)
        map_xy: Tensor,  # (B, Q_m, 2) [m]
        ego_status: Tensor,  # (B, 5) vad.conventions.EgoStatus, used only if configured
    ) -> Tensor:  # (B, C, T_f, 2) [m]
        b, _, d = agent_feats.shape
        ego = self.ego_query.weight[None].expand(b, 1, d).to(agent_feats.dtype)
        ego_pos = self.pe_ego(agent_xy.new_zeros(b, 1, 2))
        after_agents = ego
        for layer in self.ego_agent:
            after_agents = layer(after_agents, ego_pos, agent_feats, self.pe1(agent_xy))
        after_map = after_agents
        for layer in self.ego_map:
            after_map = layer(after_map, ego_pos, map_feats, self.pe2(map_xy))
        parts = [after_agents[:, 0], after_map[:, 0]]
        if self.use_ego_status:
            parts.append(ego_status.to(agent_feats.dtype))
        steps = self.plan_branch(torch.cat(parts, -1)).view(b, len(Command), T_FUTURE, 2)
        plans = steps.cumsum(2)
        if self.prior != "none":  # the same kinematic plan under every command, plus the learned residual
            plans = plans + prior_plan(ego_status.float(), self.prior).to(plans.dtype)[:, None]
        return plans
