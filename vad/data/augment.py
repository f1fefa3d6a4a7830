"""Photometric augmentation of camera images for training (colour only: geometry and calibration unchanged)."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from vad.data.config import DataConfig

# RGB <-> YIQ (NTSC): hue is the angle of the (I, Q) chroma vector, so a hue shift is a rotation there.
_RGB_TO_YIQ = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
_YIQ_TO_RGB = torch.linalg.inv(_RGB_TO_YIQ)


class Photometric:
    """Random brightness, contrast, saturation (torchvision ColorJitter) and hue, drawn per camera image.

    The hue shift rotates chroma in YIQ space (one 3x3 matrix per image): ~10x faster than torchvision's
    HSV round trip at 640x360 and close to it for the small shifts used in training.
    """

    def __init__(self, cfg: DataConfig):
        from torchvision.transforms import ColorJitter  # torchvision's tested colour ops

        self.jitter = ColorJitter(brightness=cfg.brightness, contrast=cfg.contrast, saturation=cfg.saturation)
        self.hue = cfg.hue

    def __call__(self, image: Tensor) -> Tensor:
        """(3, H, W) float RGB in [0, 1] -> same shape, still in [0, 1]."""
        out = self.jitter(image)
        if self.hue > 0:
            a = (torch.rand(()) * 2 - 1).item() * self.hue * 2 * math.pi
            rot = torch.tensor([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])
            m = _YIQ_TO_RGB @ rot @ _RGB_TO_YIQ
            out = torch.einsum("ij,jhw->ihw", m, out)
        return out.clamp_(0.0, 1.0)


def build_augment(cfg: DataConfig, train: bool) -> Photometric | None:
    """The augmentation for a split: only for training and only where the config enables it."""
    return Photometric(cfg) if (train and cfg.augment) else None
