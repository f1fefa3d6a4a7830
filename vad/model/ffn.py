"""The transformer feed-forward block (two linear layers, ReLU, dropout, residual)."""

from __future__ import annotations

from torch import Tensor, nn


class FFN(nn.Module):
    def __init__(self, dims: int, hidden: int, dropout: float):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(dims, hidden), nn.ReLU(inplace=True), nn.Dropout(dropout), nn.Linear(hidden, dims), nn.Dropout(dropout)
        )

    def forward(self, x: Tensor) -> Tensor:
        return x + self.net(x)
