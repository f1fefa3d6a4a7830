"""The paper's three vectorized planning constraints as losses, on the *predicted* scene (detached, so
they shape the plan, not the perception).

- ego-agent collision: per future step, the closest confident agent (score > 0.5) within 3.0 m of the
  waypoint; inside the safety box (|dx| < 3.0 m longitudinal and |dy| < 1.5 m lateral, t0-frame axes) the
  loss is (3.0 - |dx|) + (1.5 - |dy|), zero outside it;
- ego-boundary overstepping: per step, max(0, 1.0 - distance from the waypoint to the nearest confident
  boundary polyline), measured to the polyline's segments (the paper's text; see docs/model.md);
- ego-lane direction: per step, where the nearest confident divider segment lies within 2.0 m, the angle
  between the step's displacement and that segment, modulo pi.
Each is averaged over the T_f steps and the batch.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from vad.losses.config import LossConfig
from vad.losses.segments import point_segment_distance, polyline_segments

_MIN_STEP = 1e-2  # [m] shorter plan steps have no direction


def collision_loss(plan: Tensor, agent_traj: Tensor, agent_score: Tensor, cfg: LossConfig) -> Tensor:
    """plan (B, T, 2) [m], agent_traj (B, Q, T, 2) [m] absolute, agent_score (B, Q) -> scalar."""
    if agent_traj.shape[1] == 0:
        return plan.sum() * 0.0
    delta = plan[:, None] - agent_traj  # (B, Q, T, 2)
    dist = delta.detach().norm(dim=-1)
    usable = (agent_score > cfg.agent_score_thresh)[:, :, None] & (dist < cfg.agent_range)
    closest = dist.masked_fill(~usable, math.inf).argmin(1)  # (B, T)
    has = usable.any(1)  # (B, T)
    picked = delta.gather(1, closest[:, None, :, None].expand(-1, 1, -1, 2)).squeeze(1).abs()  # (B, T, 2)
    lon = cfg.col_longitudinal - picked[..., 0]
    lat = cfg.col_lateral - picked[..., 1]
    inside = has & (lon > 0) & (lat > 0)
    return torch.where(inside, lon + lat, torch.zeros_like(lon)).mean()


def boundary_loss(plan: Tensor, map_points: Tensor, boundary_score: Tensor, cfg: LossConfig) -> Tensor:
    """plan (B, T, 2), map_points (B, M, P, 2) [m], boundary_score (B, M) -> scalar."""
    if map_points.shape[1] == 0:
        return plan.sum() * 0.0
    start, end = polyline_segments(map_points)
    dist = point_segment_distance(plan, start, end)  # (B, T, S)
    seg_ok = (boundary_score > cfg.map_score_thresh).repeat_interleave(map_points.shape[2] - 1, 1)  # (B, S)
    nearest = dist.masked_fill(~seg_ok[:, None], math.inf).min(-1).values  # (B, T)
    has = seg_ok.any(-1)[:, None].expand_as(nearest)
    pen = (cfg.bound_dist - nearest.clamp(max=cfg.bound_dist)).clamp(min=0)
    return torch.where(has, pen, torch.zeros_like(pen)).mean()


def direction_loss(plan: Tensor, map_points: Tensor, divider_score: Tensor, cfg: LossConfig) -> Tensor:
    """plan (B, T, 2), map_points (B, M, P, 2) [m], divider_score (B, M) -> scalar [rad]."""
    if map_points.shape[1] == 0:
        return plan.sum() * 0.0
    start, end = polyline_segments(map_points)
    dist = point_segment_distance(plan, start, end)  # (B, T, S)
    seg_ok = (divider_score > cfg.map_score_thresh).repeat_interleave(map_points.shape[2] - 1, 1)
    dist = dist.masked_fill(~seg_ok[:, None], math.inf)
    nearest, idx = dist.min(-1)  # (B, T)
    lane = (end - start).gather(1, idx[..., None].expand(-1, -1, 2))  # (B, T, 2)
    prev = torch.cat([plan.new_zeros(plan.shape[0], 1, 2), plan[:, :-1]], 1)
    step = plan - prev  # (B, T, 2)
    ok = (nearest < cfg.dir_range) & (step.detach().norm(dim=-1) > _MIN_STEP) & (lane.norm(dim=-1) > 1e-6)
    safe_step = torch.where(ok[..., None], step, torch.ones_like(step))
    safe_lane = torch.where(ok[..., None], lane, torch.ones_like(lane))
    cross = safe_step[..., 0] * safe_lane[..., 1] - safe_step[..., 1] * safe_lane[..., 0]
    dot = (safe_step * safe_lane).sum(-1)
    angle = torch.atan2(cross.abs(), dot)  # [0, pi]
    angle = torch.minimum(angle, math.pi - angle)  # a lane divider has no direction: modulo pi
    return torch.where(ok, angle, torch.zeros_like(angle)).mean()
