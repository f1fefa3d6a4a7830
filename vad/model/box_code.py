"""Box code used inside the network and by the losses: boxes (…, 9) <-> code (…, 10).

Code layout: x, y [m], z [m], log l, log w, log h, sin yaw, cos yaw, vx, vy [m/s] (yaw as sin/cos, sizes
as logs, as the BEVFormer / VAD code base normalises boxes). Boxes follow vad.conventions.Box.
"""

from __future__ import annotations

from enum import IntEnum

import torch
from torch import Tensor

from vad.conventions import Box


class Code(IntEnum):
    X = 0
    Y = 1
    Z = 2
    LOG_L = 3
    LOG_W = 4
    LOG_H = 5
    SIN = 6
    COS = 7
    VX = 8
    VY = 9


CODE_DIM = len(Code)


def encode_boxes(boxes: Tensor) -> Tensor:
    """(…, 9) boxes -> (…, 10) code."""
    sizes = boxes[..., Box.L : Box.H + 1].clamp(min=1e-3).log()
    yaw = boxes[..., Box.YAW]
    return torch.cat(
        [boxes[..., Box.X : Box.Z + 1], sizes, yaw.sin()[..., None], yaw.cos()[..., None], boxes[..., Box.VX : Box.VY + 1]],
        -1,
    )


def decode_boxes(code: Tensor) -> Tensor:
    """(…, 10) code -> (…, 9) boxes (sizes exp'd, log-sizes clamped to stay finite; yaw = atan2(sin, cos))."""
    sizes = code[..., Code.LOG_L : Code.LOG_H + 1].clamp(-10.0, 6.0).exp()
    yaw = torch.atan2(code[..., Code.SIN], code[..., Code.COS])
    return torch.cat([code[..., Code.X : Code.Z + 1], sizes, yaw[..., None], code[..., Code.VX : Code.VY + 1]], -1)
