"""Agent tracks the ego-agent constraint uses: each considered agent's box moved along its mode(s).

A track is one (agent, mode): box-centre positions at t = 0..T (t0 = the box), headings from the motion
(the box yaw while it barely moves), the box size. Agents below the score threshold are dropped; one track
per agent (its most probable mode) unless `multimodal`, then every mode with probability >= the threshold.
An agent without modes stays where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safety.input import FilterInput


@dataclass(frozen=True)
class Tracks:
    centers: np.ndarray  # (A, T+1, 2) [m] box centres, index 0 = t0
    yaws: np.ndarray  # (A, T+1) [rad]
    sizes: np.ndarray  # (A, 2) [m] length, width
    agent: np.ndarray  # (A,) index into the input's agents
    prob: np.ndarray  # (A,) mode probability (1.0 for agents without modes)

    def __len__(self) -> int:
        return len(self.agent)

    def subset(self, idx: np.ndarray) -> Tracks:
        return Tracks(self.centers[idx], self.yaws[idx], self.sizes[idx], self.agent[idx], self.prob[idx])


def agent_tracks(inp: FilterInput, cfg) -> Tracks:
    """`cfg`: a FilterConfig (score / mode thresholds, multimodal, static_motion). Tracks are ordered by
    agent, then by mode; vectorised over agents and modes (the filter builds them once per plan)."""
    T = inp.horizon
    boxes = np.asarray(inp.agent_boxes, np.float64).reshape(-1, 5)
    n = len(boxes)
    scores = np.asarray(inp.agent_scores, np.float64).reshape(n)
    mask = np.asarray(inp.mode_mask, bool)
    K = mask.shape[1] if mask.ndim == 2 and n else 0
    mask = mask.reshape(n, K)
    probs = np.asarray(inp.mode_probs, np.float64).reshape(n, K) if K else np.zeros((n, 0))
    p = np.where(mask, probs, -np.inf)
    if cfg.multimodal:
        pick = mask & ((p >= cfg.mode_prob_threshold) | (p == p.max(1, initial=-np.inf)[:, None]))
    else:
        pick = np.zeros((n, K), bool)
        if K:
            pick[np.arange(n), np.argmax(p, axis=1)] = True  # the first most probable mode
            pick &= mask
    # column K: the agent's box standing still, for agents without any mode
    sel = np.hstack([pick, ~mask.any(1, keepdims=True)]) & (scores >= cfg.agent_score_threshold)[:, None]
    agent, mode = np.nonzero(sel)  # agent-major, modes in order
    A = len(agent)
    if A == 0:
        return Tracks(np.zeros((0, T + 1, 2)), np.zeros((0, T + 1)), np.zeros((0, 2)), np.zeros(0, int), np.zeros(0))
    centers = np.repeat(boxes[agent, None, :2], T + 1, axis=1)  # (A, T+1, 2)
    moved = mode < K
    if moved.any():
        centers[moved, 1:] = np.asarray(inp.mode_trajs, np.float64)[agent[moved], mode[moved]]
    d = np.diff(centers, axis=1)  # (A, T, 2)
    moving = np.linalg.norm(d, axis=2) >= cfg.static_motion
    ang = np.concatenate([boxes[agent, 4:5], np.arctan2(d[..., 1], d[..., 0])], axis=1)  # (A, T+1)
    # the heading of the last step that moved (index 0 = the box yaw where none has yet)
    last = np.maximum.accumulate(np.where(np.hstack([np.ones((A, 1), bool), moving]), np.arange(T + 1), 0), axis=1)
    yaws = np.take_along_axis(ang, last, axis=1)
    prob = np.ones(A)
    prob[moved] = probs[agent[moved], mode[moved]]
    return Tracks(centers, yaws, boxes[agent, 2:4].copy(), agent, prob)


def interpolate(tracks: Tracks, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Track poses at the sub-steps of every interval: centres (A, T, S, 2) [m], yaws (A, T, S) [rad]."""
    prev, nxt = tracks.centers[:, :-1], tracks.centers[:, 1:]
    alpha = np.arange(1, substeps + 1) / substeps
    pos = prev[:, :, None, :] + alpha[None, None, :, None] * (nxt - prev)[:, :, None, :]
    yaw = np.repeat(tracks.yaws[:, 1:, None], substeps, axis=2)
    return pos, yaw
