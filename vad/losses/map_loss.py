"""Map loss of one decoder layer: Hungarian matching (focal + ordered point cost, minimised over each
polyline's equivalent orderings), then focal classification, the Manhattan point loss against the best
ordering (normalised coordinates, summed over points, per ground-truth instance) and the edge-direction
cosine loss (MapTR's)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from vad.losses.config import LossConfig
from vad.losses.focal import focal_cost, focal_loss_sum, one_hot_targets
from vad.losses.hungarian import hungarian
from vad.losses.normalizer import global_count
from vad.losses.polyline_orderings import equivalent_orderings
from vad.model.bev_grid import denormalize_xy, normalize_xy

_INVALID = 1e6  # cost of a padded ordering


def _ordered_l1(pred: Tensor, orderings: Tensor, valid: Tensor) -> Tensor:
    """pred (Q, P, 2), orderings (G, O, P, 2), valid (G, O) -> (Q, G, O) summed |diff| (invalid: huge)."""
    cost = (pred[:, None, None] - orderings[None]).abs().sum((-1, -2))
    return cost.masked_fill(~valid[None], _INVALID)


def match_map(
    logits: Tensor,  # (B, Q, 3)
    points: Tensor,  # (B, Q, P, 2) [m]
    gt_points: Tensor,  # (B, M, P, 2) [m]
    gt_labels: Tensor,  # (B, M)
    gt_mask: Tensor,  # (B, M) bool
    cfg: LossConfig,
) -> list[tuple[Tensor, Tensor, Tensor]]:
    """Per sample, (query indices, slot indices, best ordering (n, P, 2) in normalised coordinates)."""
    out = []
    with torch.no_grad():
        for b in range(logits.shape[0]):
            slots = gt_mask[b].nonzero().squeeze(1)
            if slots.numel() == 0:
                out.append((slots, slots, points.new_zeros(0, points.shape[2], 2)))
                continue
            orderings, valid = equivalent_orderings(normalize_xy(gt_points[b, slots].float()), gt_labels[b, slots])
            pts = _ordered_l1(normalize_xy(points[b].float()), orderings, valid)  # (Q, G, O)
            best_cost, best_o = pts.min(-1)
            cost = cfg.match_map_cls * focal_cost(logits[b], gt_labels[b, slots], cfg.focal_alpha, cfg.focal_gamma)
            q, g = hungarian(cost + cfg.match_map_pts * best_cost)
            best = orderings[g, best_o[q, g]]  # (n, P, 2)
            out.append((q, slots[g], best))
    return out


def map_losses(
    logits: Tensor, points: Tensor, gt_labels: Tensor, matches: list[tuple[Tensor, Tensor, Tensor]], cfg: LossConfig
) -> dict[str, Tensor]:
    """-> {"cls", "pts", "dir"}, each per ground-truth instance (unweighted by the term weights)."""
    num_gt = global_count(sum(int(q.numel()) for q, _, _ in matches))
    b_idx = torch.cat([torch.full_like(q, b) for b, (q, _, _) in enumerate(matches)])
    q_idx = torch.cat([q for q, _, _ in matches])
    g_idx = torch.cat([g for _, g, _ in matches])
    target = one_hot_targets(tuple(logits.shape), (b_idx, q_idx, gt_labels[b_idx, g_idx]), logits.device)
    cls = focal_loss_sum(logits.float(), target, cfg.focal_alpha, cfg.focal_gamma) / num_gt
    if q_idx.numel() == 0:
        zero = points.sum() * 0.0
        return {"cls": cls, "pts": zero, "dir": zero}
    best = torch.cat([o for _, _, o in matches])  # (n, P, 2) normalised
    pred = normalize_xy(points[b_idx, q_idx].float())
    pts = (pred - best).abs().sum() / num_gt
    pred_m, gt_m = denormalize_xy(pred), denormalize_xy(best)  # edge directions compared in metres
    pred_edges = pred_m[:, 1:] - pred_m[:, :-1]
    gt_edges = gt_m[:, 1:] - gt_m[:, :-1]
    direction = (1.0 - F.cosine_similarity(pred_edges, gt_edges, dim=-1, eps=1e-6)).sum() / num_gt
    return {"cls": cls, "pts": pts, "dir": direction}
