"""Position encodings: learned BEV row/column embeddings, and a sine + MLP encoding of metric 2D points."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from vad.model.bev_grid import normalize_xy


class LearnedBEVPosition(nn.Module):
    """(H * W, D): half the channels from the row (x), half from the column (y)."""

    def __init__(self, h: int, w: int, dims: int):
        super().__init__()
        self.h, self.w = h, w
        self.row = nn.Embedding(h, dims // 2)
        self.col = nn.Embedding(w, dims - dims // 2)

    def forward(self) -> Tensor:
        rows = self.row.weight[:, None].expand(self.h, self.w, -1)
        cols = self.col.weight[None].expand(self.h, self.w, -1)
        return torch.cat([rows, cols], -1).reshape(self.h * self.w, -1)


def sine_embed(uv: Tensor, dims: int, temperature: float = 10000.0) -> Tensor:
    """(..., 2) in [0, 1] -> (..., dims) sine/cosine features (DETR's, per coordinate)."""
    half = dims // 2
    freq = temperature ** (2 * (torch.arange(half // 2, device=uv.device, dtype=torch.float32)) / half)
    angles = uv[..., None].float() * (2 * math.pi) / freq  # (..., 2, half/2)
    emb = torch.cat([angles.sin(), angles.cos()], -1).flatten(-2)  # (..., 2 * (half/2) * 2)
    if emb.shape[-1] < dims:
        emb = torch.cat([emb, emb.new_zeros(*emb.shape[:-1], dims - emb.shape[-1])], -1)
    return emb.to(uv.dtype)


class PointEncoding(nn.Module):
    """Metric (x, y) [m] in the t0 ego frame -> (…, D) embedding: sine features of the normalised point + MLP."""

    def __init__(self, dims: int):
        super().__init__()
        self.dims = dims
        self.mlp = nn.Sequential(nn.Linear(dims, dims), nn.ReLU(inplace=True), nn.Linear(dims, dims))

    def forward(self, xy: Tensor) -> Tensor:
        return self.mlp(sine_embed(normalize_xy(xy), self.dims))
