"""Motion loss on the matched agents (final decoder layer's matching): winner-takes-all over the K modes
by the displacement at the last valid future step, L1 on the best mode's offsets, focal loss on the mode
scores with the best mode as the positive. Offsets are relative to each agent's own centre."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from vad.conventions import Box
from vad.losses.config import LossConfig
from vad.losses.focal import focal_loss_sum
from vad.losses.normalizer import global_count


def motion_losses(
    offsets: Tensor,  # (B, Q, K, T, 2) [m] predicted, relative to the predicted centre
    mode_logits: Tensor,  # (B, Q, K)
    gt_boxes: Tensor,  # (B, A, 9)
    gt_future: Tensor,  # (B, A, T, 2) [m] absolute
    gt_future_mask: Tensor,  # (B, A, T) bool
    matches: list[tuple[Tensor, Tensor]],
    cfg: LossConfig,
) -> dict[str, Tensor]:
    b_idx = torch.cat([torch.full_like(q, b) for b, (q, _) in enumerate(matches)])
    q_idx = torch.cat([q for q, _ in matches])
    g_idx = torch.cat([g for _, g in matches])
    mask = gt_future_mask[b_idx, g_idx]  # (n, T)
    keep = mask.any(-1)
    if not bool(keep.any()):
        global_count(0)  # every process joins the same all-reduces, whatever its share holds
        zero = offsets.sum() * 0.0 + mode_logits.sum() * 0.0
        return {"reg": zero, "cls": zero}
    b_idx, q_idx, g_idx, mask = b_idx[keep], q_idx[keep], g_idx[keep], mask[keep]
    pred = offsets[b_idx, q_idx].float()  # (n, K, T, 2)
    target = (gt_future[b_idx, g_idx] - gt_boxes[b_idx, g_idx, None, Box.X : Box.Y + 1]).float()  # (n, T, 2)
    steps = torch.arange(mask.shape[1], device=mask.device)
    last = torch.where(mask, steps, -1).max(-1).values  # (n,) last valid step
    n = pred.shape[0]
    rows = torch.arange(n, device=pred.device)
    final_err = (pred[rows, :, last] - target[rows, last][:, None]).norm(dim=-1)  # (n, K)
    best = final_err.argmin(-1).detach()
    err = (pred[rows, best] - target).abs().sum(-1) * mask  # (n, T)
    n = global_count(n)  # matched agents, over all processes
    reg = err.sum() / n
    cls = focal_loss_sum(mode_logits[b_idx, q_idx].float(), F.one_hot(best, mode_logits.shape[-1]), cfg.focal_alpha, cfg.focal_gamma) / n
    return {"reg": reg, "cls": cls}
