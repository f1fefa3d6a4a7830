"""The objective both backends minimise: stay close to the raw plan, per step, smoothly.

cost(p) = sum_t w_t |p_t - r_t|^2 + smooth_weight * sum_t |second difference of (p - r)|^2 (deviation at t0 = 0),
i.e. (z - r)^T H (z - r) over z = [x_1, y_1, ..., x_T, y_T]. A feasible raw plan costs 0, so it is the optimum.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def cost_matrix(T: int, cfg) -> np.ndarray:
    """(2T, 2T) H, symmetric positive definite."""
    return np.kron(step_cost_matrix(T, cfg), np.eye(2))


def step_cost_matrix(T: int, cfg) -> np.ndarray:
    """(T, T) the same cost over one coordinate per step (the re-timing's arc lengths use it as it is)."""
    w = np.asarray(cfg.step_weights, np.float64) if cfg.step_weights else np.ones(T)
    if len(w) != T:
        raise ValueError(f"filter.step_weights has {len(w)} values for a {T}-step plan")
    H1 = np.diag(np.maximum(w, 1e-6))
    D = np.zeros((T, T))  # second differences of e_1..e_T with e_0 = 0: rows t = 1..T-1 (0-based 0..T-2)
    for t in range(T - 1):
        D[t, t + 1] = 1.0
        D[t, t] = -2.0
        if t >= 1:
            D[t, t - 1] = 1.0
    return H1 + cfg.smooth_weight * D.T @ D


@lru_cache(maxsize=16)
def difference_matrix(T: int) -> np.ndarray:
    """(2T, 2T) maps z to the stacked segments dp_t = p_t - p_{t-1} (p_0 = 0); read-only, built once per T."""
    D = np.kron(np.eye(T) - np.eye(T, k=-1), np.eye(2))
    D.flags.writeable = False
    return D
