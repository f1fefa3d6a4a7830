"""Optimal one-to-one assignment of queries to ground truth (scipy's linear_sum_assignment)."""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor

_BIG = 1e8  # stands in for non-finite costs so the solver never fails


def hungarian(cost: Tensor) -> tuple[Tensor, Tensor]:
    """(Q, G) cost -> (query indices, gt indices), each (min(Q, G),) long, sorted by gt index."""
    if cost.numel() == 0:
        empty = torch.zeros(0, dtype=torch.long, device=cost.device)
        return empty, empty
    c = np.nan_to_num(cost.detach().float().cpu().numpy(), nan=_BIG, posinf=_BIG, neginf=-_BIG)
    rows, cols = linear_sum_assignment(c)
    order = np.argsort(cols)
    return (
        torch.as_tensor(rows[order], dtype=torch.long, device=cost.device),
        torch.as_tensor(cols[order], dtype=torch.long, device=cost.device),
    )
