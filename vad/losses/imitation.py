"""Imitation loss: L1 between the plan for the given command and the logged ego future, over valid steps."""

from __future__ import annotations

from torch import Tensor

from vad.losses.normalizer import global_count


def imitation_loss(plan: Tensor, ego_future: Tensor, mask: Tensor) -> Tensor:
    """plan, ego_future (B, T, 2) [m], mask (B, T) bool -> mean |diff| over valid coordinates [m]."""
    m = mask[..., None].to(plan.dtype)
    return ((plan - ego_future).abs() * m).sum() / global_count(2.0 * m.sum())
