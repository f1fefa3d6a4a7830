"""Settings of `vad demo` (the README's main command): sizes of the full run and of `--quick`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DemoConfig:
    preset: str = "configs/nano.toml"  # model preset trained by the demo (relative to the repository)
    scenes: int = 30  # synthetic scenes (~20 s each; every 5th is a validation scene)
    image_size: tuple[int, int] = (224, 128)  # (W, H) [px] rendered; the loader resizes to the preset's input
    train_minutes: float = 20.0  # [min] training budget per model variant (the two train side by side)
    backends: tuple[str, ...] = ("qp", "nlp")
    quick_scenes: int = 2
    quick_scene_seconds: float = 6.0  # [s]
    quick_steps: int = 6
    workers: int = 2  # processes of the synthetic world and of the safety filter
