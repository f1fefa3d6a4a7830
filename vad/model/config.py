"""Settings of the VAD network. Presets (configs/*.toml) override these."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ModelConfig:
    embed_dims: int = 256
    use_ego_status: bool = False  # the paper's main results do not feed ego status to the planner
