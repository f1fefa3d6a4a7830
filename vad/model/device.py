"""Device choice for the model commands: 'auto' means CUDA when present, else the CPU."""

from __future__ import annotations

import torch


def device_for(name: str) -> torch.device:
    """'auto' -> cuda when present, else cpu; anything else is passed to torch.device."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)
