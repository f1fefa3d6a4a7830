"""Settings of the records -> `Sample` data pipeline (`vad.data.dataset`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DataConfig:
    image_size: tuple[int, int] = (640, 360)  # (W, H) [px] fed to the network after resizing
    queue_length: int = 1  # previous keyframes given to the temporal BEV (0 = no temporal input)
    max_agents: int = 64  # padding capacity of GT agents per sample
    max_map: int = 48  # padding capacity of GT map polylines per sample
    augment: bool = True  # photometric augmentation on the training split
    num_workers: int = 0
