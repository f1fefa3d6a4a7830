"""The contract between model and everything after it: `Prediction`.

Geometry in the t0 ego frame, SI units. B samples, Q_a agent queries, K modes, T_f future steps,
Q_m map queries, P points per polyline, C commands (vad.conventions.Command order).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import torch
from torch import Tensor


@dataclass
class Prediction:
    boxes: Tensor  # (B, Q_a, 9) decoded boxes, vad.conventions.Box layout (yaw in rad)
    class_logits: Tensor  # (B, Q_a, 10) logits over DETECTION_CLASSES (sigmoid / focal)
    motion: Tensor  # (B, Q_a, K, T_f, 2) [m] box-centre positions at t = 1..T_f (absolute, t0 frame)
    mode_logits: Tensor  # (B, Q_a, K)
    map_points: Tensor  # (B, Q_m, P, 2) [m]
    map_logits: Tensor  # (B, Q_m, 3) logits over MapClass
    plans: Tensor  # (B, C, T_f, 2) [m] rear-axle positions at t = 1..T_f, one plan per command
    plan: Tensor  # (B, T_f, 2) [m] the plan for each sample's given command
    bev: Tensor | None = None  # (B, D, H_bev, W_bev) BEV features, for plots
    aux: dict[str, object] = field(default_factory=dict)  # named intermediates, deep supervision

    def float32(self) -> Prediction:
        """This prediction with every floating tensor (aux's lists and dicts included) in fp32: the losses
        are computed in fp32 after a bf16-autocast forward pass (bf16 keeps 8 bits of mantissa, so a
        position of 10-20 m is on a 0.06-0.12 m grid)."""
        return replace(self, **{f.name: _float32(getattr(self, f.name)) for f in fields(self)})


def _float32(x):
    if isinstance(x, Tensor):
        return x.float() if x.is_floating_point() and x.dtype != torch.float32 else x
    if isinstance(x, dict):
        return {k: _float32(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(_float32(v) for v in x)
    return x
