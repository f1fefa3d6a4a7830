"""Camera images for the network: load a JPEG, resize to the configured size, normalise (ImageNet)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from vad.data.augment import Photometric
from vad.data.config import DataConfig
from vad.data.record import RecordFormatError


def load_image(path: Path, size: tuple[int, int]) -> Tensor:
    """(3, H, W) float32 RGB in [0, 1] of the image at `path`, resized to `size` = (W, H) bilinearly."""
    from PIL import Image

    if not path.is_file():
        raise RecordFormatError(f"{path}: camera image missing")
    try:
        with Image.open(path) as img:
            # JPEG: decode at the smallest DCT scale that is still >= size. The decoded image is rounded up
            # (900 rows at 1/8 are 113, of which 112.5 hold the image): resize exactly the image's extent
            # (`box`), so the result matches intrinsics scaled by size / stored size
            drafted = img.draft("RGB", size)
            box = drafted[1] if drafted is not None else None
            rgb = img.convert("RGB").resize(size, Image.BILINEAR, box=box)
    except (OSError, Image.DecompressionBombError) as e:  # the bomb: PIL refuses over 2x MAX_IMAGE_PIXELS
        raise RecordFormatError(f"{path}: not a readable image ({e})") from e
    return torch.from_numpy(np.asarray(rgb, dtype=np.uint8).copy()).permute(2, 0, 1).float().div_(255.0)


class ImagePipeline:
    """Load, resize, optionally augment, and normalise the images of one frame."""

    def __init__(self, cfg: DataConfig, augment: Photometric | None):
        self.size = tuple(cfg.image_size)
        self.augment = augment
        self.mean = torch.tensor(cfg.image_mean).view(3, 1, 1)
        self.std = torch.tensor(cfg.image_std).view(3, 1, 1)

    def __call__(self, paths: list[Path]) -> Tensor:
        """(N, 3, H, W) float32 normalised images."""
        w, h = self.size
        out = torch.empty(len(paths), 3, h, w)
        for i, p in enumerate(paths):
            img = load_image(p, (w, h))
            if self.augment is not None:
                img = self.augment(img)
            out[i] = (img - self.mean) / self.std
        return out
