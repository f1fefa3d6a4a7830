"""The BEV grid: metric t0-ego coordinates <-> normalised coordinates <-> `grid_sample` coordinates.

Row i of a BEV tensor (B, D, H, W) lies at x = X_RANGE[0] + (i + 0.5) * dx (forward), column j at
y = Y_RANGE[0] + (j + 0.5) * dy (left). "Normalised" means (x, y) mapped to [0, 1] over the ranges;
`grid_sample` wants (column, row) order, so `to_grid` swaps the two.
"""

from __future__ import annotations

import torch
from torch import Tensor

from vad.conventions import X_RANGE, Y_RANGE

_LO = (X_RANGE[0], Y_RANGE[0])
_SPAN = (X_RANGE[1] - X_RANGE[0], Y_RANGE[1] - Y_RANGE[0])


def normalize_xy(xy: Tensor) -> Tensor:
    """(..., 2) [m] -> (..., 2) in [0, 1] over the perception range."""
    lo = xy.new_tensor(_LO)
    span = xy.new_tensor(_SPAN)
    return (xy - lo) / span


def denormalize_xy(uv: Tensor) -> Tensor:
    """(..., 2) in [0, 1] -> (..., 2) [m]."""
    return uv * uv.new_tensor(_SPAN) + uv.new_tensor(_LO)


def to_grid(uv: Tensor) -> Tensor:
    """Normalised (x, y) -> `grid_sample` order (column = y, row = x), still in [0, 1]."""
    return uv.flip(-1)


def cell_centers(h: int, w: int, device: torch.device | None = None) -> Tensor:
    """(H, W, 2) [m] metric (x, y) of every BEV cell centre."""
    u = (torch.arange(h, device=device, dtype=torch.float32) + 0.5) / h
    v = (torch.arange(w, device=device, dtype=torch.float32) + 0.5) / w
    uv = torch.stack(torch.meshgrid(u, v, indexing="ij"), dim=-1)
    return denormalize_xy(uv)


def inverse_sigmoid(x: Tensor, eps: float = 1e-5) -> Tensor:
    """logit(x) clamped away from 0 and 1 (for iterative reference-point refinement)."""
    x = x.clamp(eps, 1 - eps)
    return torch.log(x / (1 - x))
