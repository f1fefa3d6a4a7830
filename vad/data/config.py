"""Settings of the records -> `Sample` data pipeline (`vad.data.dataset`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DataConfig:
    image_size: tuple[int, int] = (640, 360)  # (W, H) [px] fed to the network after resizing
    queue_length: int = 1  # previous keyframes given to the temporal BEV (0 = no temporal input)
    max_agents: int = 64  # padding capacity of GT agents per sample (the nearest are kept beyond it)
    max_map: int = 48  # padding capacity of GT map polylines per sample (the nearest are kept beyond it)
    augment: bool = True  # photometric augmentation on the training split
    num_workers: int = 0
    # photometric augmentation strengths (vad.data.augment), as torchvision ColorJitter takes them
    brightness: float = 0.2  # factor range 1 +- brightness
    contrast: float = 0.3  # factor range 1 +- contrast
    saturation: float = 0.3  # factor range 1 +- saturation
    hue: float = 0.05  # shift range +- hue (fraction of the colour circle)
    # ImageNet normalisation of RGB in [0, 1]
    image_mean: tuple[float, float, float] = (0.485, 0.456, 0.406)
    image_std: tuple[float, float, float] = (0.229, 0.224, 0.225)
