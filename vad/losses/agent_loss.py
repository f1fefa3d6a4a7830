"""Agent detection loss of one decoder layer: Hungarian matching (focal + L1 box-code cost), then focal
classification over all queries and L1 on the matched box codes, both per ground-truth agent."""

from __future__ import annotations

import torch
from torch import Tensor

from vad.losses.config import LossConfig
from vad.losses.focal import focal_cost, focal_loss_sum, one_hot_targets
from vad.losses.hungarian import hungarian
from vad.losses.normalizer import global_count
from vad.model.box_code import encode_boxes

_MATCH_DIMS = 8  # the code base matches on centre, size and yaw; velocity only enters the loss


def match_agents(
    logits: Tensor,  # (B, Q, 10)
    codes: Tensor,  # (B, Q, 10)
    gt_boxes: Tensor,  # (B, A, 9)
    gt_labels: Tensor,  # (B, A)
    gt_mask: Tensor,  # (B, A) bool
    cfg: LossConfig,
) -> list[tuple[Tensor, Tensor]]:
    """Per sample, (query indices, indices into the sample's A slots)."""
    out = []
    with torch.no_grad():
        for b in range(logits.shape[0]):
            slots = gt_mask[b].nonzero().squeeze(1)
            if slots.numel() == 0:
                out.append((slots, slots))
                continue
            gt_code = encode_boxes(gt_boxes[b, slots].float())
            cost = cfg.match_agent_cls * focal_cost(logits[b], gt_labels[b, slots], cfg.focal_alpha, cfg.focal_gamma)
            cost = cost + cfg.match_agent_box * torch.cdist(codes[b, :, :_MATCH_DIMS].float(), gt_code[:, :_MATCH_DIMS], p=1)
            q, g = hungarian(cost)
            out.append((q, slots[g]))
    return out


def agent_losses(
    logits: Tensor, codes: Tensor, gt_boxes: Tensor, gt_labels: Tensor, matches: list[tuple[Tensor, Tensor]], cfg: LossConfig
) -> dict[str, Tensor]:
    """-> {"cls": focal / N_gt, "box": weighted L1 / N_gt} (unweighted by the term weights)."""
    num_gt = global_count(sum(int(q.numel()) for q, _ in matches))
    b_idx = torch.cat([torch.full_like(q, b) for b, (q, _) in enumerate(matches)])
    q_idx = torch.cat([q for q, _ in matches])
    g_idx = torch.cat([g for _, g in matches])
    labels = gt_labels[b_idx, g_idx]
    target = one_hot_targets(tuple(logits.shape), (b_idx, q_idx, labels), logits.device)
    cls = focal_loss_sum(logits.float(), target, cfg.focal_alpha, cfg.focal_gamma) / num_gt
    weights = torch.tensor(cfg.box_code_weights, device=codes.device)
    if q_idx.numel():
        diff = (codes[b_idx, q_idx].float() - encode_boxes(gt_boxes[b_idx, g_idx].float())).abs()
        box = (diff * weights).sum() / num_gt
    else:
        box = codes.sum() * 0.0
    return {"cls": cls, "box": box}
