"""Planning L2: distance between planned and GT ego rear-axle positions at each waypoint."""

from __future__ import annotations

import numpy as np


def l2_per_step(plan: np.ndarray, gt: np.ndarray, gt_mask: np.ndarray | None = None) -> np.ndarray:
    """(T,) [m] |plan_t - gt_t|, NaN where the GT waypoint is invalid.

    plan, gt: (T, 2) [m] rear-axle positions at t = 1..T in the t0 ego frame; gt_mask: (T,) bool.
    """
    plan = np.asarray(plan, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if plan.shape != gt.shape or plan.ndim != 2 or plan.shape[1] != 2:
        raise ValueError(f"plan {plan.shape} and gt {gt.shape} must both be (T, 2)")
    err = np.linalg.norm(plan - gt, axis=1)
    if gt_mask is not None:
        err = np.where(np.asarray(gt_mask, dtype=bool), err, np.nan)
    return err
