"""Optimizer and learning-rate schedule: AdamW with a slower backbone, linear warmup then cosine decay."""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn

from vad.train.config import TrainConfig


def build_optimizer(model: nn.Module, cfg: TrainConfig) -> torch.optim.AdamW:
    """Two parameter groups: the image backbone at lr * backbone_lr_mult, everything else at lr."""
    backbone, rest = [], []
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        (backbone if name.startswith(("backbone.", "module.backbone.")) else rest).append(p)
    groups = [{"params": rest, "lr": cfg.lr, "name": "main"}]
    if backbone:
        groups.append({"params": backbone, "lr": cfg.lr * cfg.backbone_lr_mult, "name": "backbone"})
    return torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay, eps=cfg.adam_eps)


def lr_factor(step: int, total_steps: int, cfg: TrainConfig) -> float:
    """Multiplier of the base lr at optimizer step `step` (0-based)."""
    warmup = min(cfg.warmup_steps, max(total_steps // 10, 1)) if total_steps > 0 else cfg.warmup_steps
    if step < warmup:
        return cfg.warmup_ratio + (1.0 - cfg.warmup_ratio) * step / warmup
    if total_steps <= warmup:
        return 1.0
    progress = min((step - warmup) / (total_steps - warmup), 1.0)
    return cfg.min_lr_ratio + (1.0 - cfg.min_lr_ratio) * 0.5 * (1.0 + math.cos(math.pi * progress))


def progress_factor(progress: float, cfg: TrainConfig) -> float:
    """Multiplier of the base lr at `progress` in [0, 1] of a time-bounded run: warmup, then cosine."""
    w = cfg.warmup_fraction
    if progress < w:
        return cfg.warmup_ratio + (1.0 - cfg.warmup_ratio) * progress / w
    p = min((progress - w) / max(1.0 - w, 1e-9), 1.0)
    return cfg.min_lr_ratio + (1.0 - cfg.min_lr_ratio) * 0.5 * (1.0 + math.cos(math.pi * p))


def build_scheduler(optimizer: torch.optim.Optimizer, total_steps: int, cfg: TrainConfig,
                    progress: Callable[[], float] | None = None):
    """By optimizer steps out of `total_steps`, or, given `progress` (elapsed fraction of a time budget), by time."""
    if progress is not None:
        return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda _s: progress_factor(progress(), cfg))
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: lr_factor(s, total_steps, cfg))
