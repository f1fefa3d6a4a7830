"""Align a previous frame's BEV to the current ego frame by the ego motion between the two frames.

For every cell centre of the current grid, its position in the previous ego frame is found through the
inverse of `prev_to_cur`; the previous BEV is sampled there (bilinear, zeros outside its grid).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from vad.model.bev_grid import cell_centers, normalize_xy, to_grid


def align_bev(prev_bev: Tensor, prev_to_cur: Tensor) -> Tensor:
    """prev_bev (B, D, H, W) in the previous ego frame, prev_to_cur (B, 4, 4) -> (B, D, H, W) current frame."""
    b, _, h, w = prev_bev.shape
    xy = cell_centers(h, w, prev_bev.device).view(1, h * w, 2)  # [m] current frame
    homo = torch.cat([xy, torch.zeros_like(xy[..., :1]), torch.ones_like(xy[..., :1])], -1)  # (1, HW, 4)
    cur_to_prev = torch.linalg.inv(prev_to_cur.float())  # (B, 4, 4)
    in_prev = torch.einsum("bij,bqj->bqi", cur_to_prev, homo.expand(b, -1, -1))[..., :2]  # (B, HW, 2) [m]
    grid = 2.0 * to_grid(normalize_xy(in_prev)) - 1.0
    return F.grid_sample(
        prev_bev, grid.view(b, h, w, 2).to(prev_bev.dtype), mode="bilinear", padding_mode="zeros", align_corners=False
    )
