"""Optimiser, schedule and run-length settings of `vad train`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TrainConfig:
    batch_size: int = 1
    lr: float = 2e-4
    weight_decay: float = 0.01
    steps: int = 0  # optimizer-step budget; 0 = use `epochs`
    epochs: int = 1
