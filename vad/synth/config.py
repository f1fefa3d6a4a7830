"""Settings of the synthetic nuScenes-format world (`vad data synth`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SynthConfig:
    scenes: int = 10
    seed: int = 0
    image_size: tuple[int, int] = (320, 180)  # (W, H) [px] of the rendered camera JPEGs
    scene_seconds: float = 20.0  # [s] length of one scene, nuScenes-like
