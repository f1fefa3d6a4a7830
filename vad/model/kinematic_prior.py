"""Kinematic plans from the t0 ego status, the planning head's optional prior (and the matching baselines).

`prior_plan(status, kind)` (B, 5) -> (B, T_f, 2) rear-axle positions [m] in the t0 ego frame:
- "constant_velocity": the status velocity (vx, vy) held;
- "ctra": constant turn rate and acceleration: speed |v| changing at ax (never below zero), heading from the
  velocity's direction turning at the yaw rate, integrated in CTRA_SUBSTEPS sub-steps per plan step
  (midpoint rule). Differentiable and batched; eval.baselines plans the same with it.
"""

from __future__ import annotations

import torch
from torch import Tensor

from vad.conventions import DT, T_FUTURE, EgoStatus
from vad.model.config import PLAN_PRIORS

CTRA_SUBSTEPS = 10  # integration sub-steps per plan step (0.05 s)


def constant_velocity_plan(status: Tensor, steps: int = T_FUTURE, dt: float = DT) -> Tensor:
    v = status[..., [EgoStatus.VX, EgoStatus.VY]]  # (B, 2) [m/s]
    t = torch.arange(1, steps + 1, dtype=status.dtype, device=status.device) * dt  # (T,) [s]
    return t[:, None] * v[..., None, :]


def ctra_plan(status: Tensor, steps: int = T_FUTURE, dt: float = DT, substeps: int = CTRA_SUBSTEPS) -> Tensor:
    vx, vy = status[..., EgoStatus.VX], status[..., EgoStatus.VY]
    speed, heading = torch.hypot(vx, vy), torch.atan2(vy, vx)  # (B,)
    accel, rate = status[..., EgoStatus.AX], status[..., EgoStatus.YAW_RATE]
    h = dt / substeps
    k = torch.arange(0, steps * substeps + 1, dtype=status.dtype, device=status.device) * h  # (N+1,) [s]
    v = torch.clamp(speed[..., None] + accel[..., None] * k, min=0.0)  # (B, N+1) speed at each sub-step
    yaw = heading[..., None] + rate[..., None] * k  # (B, N+1)
    mid_v, mid_yaw = 0.5 * (v[..., 1:] + v[..., :-1]), 0.5 * (yaw[..., 1:] + yaw[..., :-1])
    step = torch.stack([mid_v * torch.cos(mid_yaw), mid_v * torch.sin(mid_yaw)], -1) * h  # (B, N, 2)
    return step.cumsum(-2)[..., substeps - 1 :: substeps, :]  # (B, T, 2)


def prior_plan(status: Tensor, kind: str, steps: int = T_FUTURE, dt: float = DT) -> Tensor:
    if kind == "constant_velocity":
        return constant_velocity_plan(status, steps, dt)
    if kind == "ctra":
        return ctra_plan(status, steps, dt)
    raise ValueError(f"unknown plan prior {kind!r}; valid choices: {', '.join(PLAN_PRIORS[1:])}")
