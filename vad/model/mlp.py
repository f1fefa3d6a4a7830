"""A plain multi-layer perceptron (Linear + ReLU, no activation after the last layer)."""

from __future__ import annotations

from torch import Tensor, nn


class MLP(nn.Sequential):
    def __init__(self, in_dims: int, hidden: int, out_dims: int, layers: int = 2):
        mods: list[nn.Module] = []
        dims = [in_dims] + [hidden] * (layers - 1)
        for a, b in zip(dims[:-1], dims[1:], strict=True):
            mods += [nn.Linear(a, b), nn.ReLU(inplace=True)]
        mods.append(nn.Linear(dims[-1], out_dims))
        super().__init__(*mods)

    def forward(self, x: Tensor) -> Tensor:  # noqa: D102 - typed wrapper
        return super().forward(x)
