"""Photometric augmentation of camera images for training (colour only: geometry and calibration unchanged)."""

from __future__ import annotations

from torch import Tensor

from vad.data.config import DataConfig


class Photometric:
    """Random brightness, contrast, saturation and hue, drawn independently per camera image."""

    def __init__(self, cfg: DataConfig):
        from torchvision.transforms import ColorJitter  # torchvision's tested colour ops

        self.jitter = ColorJitter(brightness=cfg.brightness, contrast=cfg.contrast, saturation=cfg.saturation, hue=cfg.hue)

    def __call__(self, image: Tensor) -> Tensor:
        """(3, H, W) float RGB in [0, 1] -> same shape, still in [0, 1]."""
        return self.jitter(image).clamp_(0.0, 1.0)


def build_augment(cfg: DataConfig, train: bool) -> Photometric | None:
    """The augmentation for a split: only for training and only where the config enables it."""
    return Photometric(cfg) if (train and cfg.augment) else None



