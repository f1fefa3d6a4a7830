"""Settings of `vad predict`: what goes into the predictions file."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PredictConfig:
    batch_size: int = 1
    max_agents: int = 100  # highest-scoring agent queries kept per sample
    max_map: int = 50  # highest-scoring map queries kept per sample
    split: str = "val"
