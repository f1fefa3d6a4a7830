"""Loss weights and thresholds (the paper's and its code base's defaults)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LossConfig:
    plan_l1: float = 1.0
