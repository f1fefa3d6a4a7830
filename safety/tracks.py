"""Agent tracks the ego-agent constraint uses: each considered agent's box moved along its mode(s).

A track is one (agent, mode): box-centre positions at t = 0..T (t0 = the box), headings from the motion
(the box yaw while it barely moves), the box size. Agents below the score threshold are dropped; one track
per agent (its most probable mode) unless `multimodal`, then every mode with probability >= the threshold.
An agent without modes stays where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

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


@njit(cache=True)
def _tracks_kernel(boxes, scores, mask, probs, trajs, score_threshold, multimodal, prob_threshold, static_motion,
                   T):  # pragma: no cover (compiled)
    n, K = mask.shape
    sel = np.zeros((n, K + 1), np.bool_)  # column K: the box standing still, for agents without any mode
    for i in range(n):
        if not scores[i] >= score_threshold:
            continue
        best, first_best, any_mode = -np.inf, 0, False
        for k in range(K):  # numpy's argmax of the masked probabilities: the first largest (0 where none)
            if mask[i, k]:
                any_mode = True
                if probs[i, k] > best:
                    best, first_best = probs[i, k], k
        if multimodal:
            for k in range(K):
                sel[i, k] = mask[i, k] and (probs[i, k] >= prob_threshold or probs[i, k] == best)
        elif K:
            sel[i, first_best] = mask[i, first_best]
        sel[i, K] = not any_mode
    A = 0
    for i in range(n):
        for k in range(K + 1):
            A += sel[i, k]
    agent = np.empty(A, np.int64)
    mode = np.empty(A, np.int64)
    centers = np.empty((A, T + 1, 2))
    yaws = np.empty((A, T + 1))
    sizes = np.empty((A, 2))
    prob = np.ones(A)
    a = 0
    for i in range(n):  # agent-major, modes in order
        for k in range(K + 1):
            if not sel[i, k]:
                continue
            agent[a], mode[a] = i, k
            centers[a, 0, 0], centers[a, 0, 1] = boxes[i, 0], boxes[i, 1]
            for t in range(T):
                if k < K:
                    centers[a, t + 1, 0], centers[a, t + 1, 1] = trajs[i, k, t, 0], trajs[i, k, t, 1]
                else:
                    centers[a, t + 1, 0], centers[a, t + 1, 1] = boxes[i, 0], boxes[i, 1]
            if k < K:
                prob[a] = probs[i, k]
            # the heading of the last step that moved (the box yaw where none has yet)
            yaws[a, 0] = heading = boxes[i, 4]
            for t in range(T):
                dx, dy = centers[a, t + 1, 0] - centers[a, t, 0], centers[a, t + 1, 1] - centers[a, t, 1]
                if np.sqrt(dx * dx + dy * dy) >= static_motion:
                    heading = np.arctan2(dy, dx)
                yaws[a, t + 1] = heading
            sizes[a, 0], sizes[a, 1] = boxes[i, 2], boxes[i, 3]
            a += 1
    return centers, yaws, sizes, agent, prob


def agent_tracks(inp: FilterInput, cfg) -> Tracks:
    """`cfg`: a FilterConfig (score / mode thresholds, multimodal, static_motion). Tracks are ordered by
    agent, then by mode; one compiled pass over agents and modes (the filter builds them once per plan)."""
    T = inp.horizon
    boxes = np.asarray(inp.agent_boxes, np.float64).reshape(-1, 5)
    n = len(boxes)
    scores = np.asarray(inp.agent_scores, np.float64).reshape(n)
    mask = np.asarray(inp.mode_mask, bool)
    K = mask.shape[1] if mask.ndim == 2 and n else 0
    mask = np.ascontiguousarray(mask.reshape(n, K))
    probs = np.ascontiguousarray(inp.mode_probs, np.float64).reshape(n, K) if K else np.zeros((n, 0))
    trajs = np.ascontiguousarray(inp.mode_trajs, np.float64).reshape(n, K, T, 2) if K else np.zeros((n, 0, T, 2))
    return Tracks(*_tracks_kernel(np.ascontiguousarray(boxes), np.ascontiguousarray(scores), mask, probs, trajs,
                                  float(cfg.agent_score_threshold), bool(cfg.multimodal),
                                  float(cfg.mode_prob_threshold), float(cfg.static_motion), int(T)))


@njit(cache=True)
def _interpolate_kernel(centers, yaws, substeps):  # pragma: no cover (compiled)
    """numpy's arithmetic: alpha = k / S (k = 1..S), pos = prev + alpha * (next - prev); yaw = next's."""
    A, T = yaws.shape[0], yaws.shape[1] - 1
    pos = np.empty((A, T, substeps, 2))
    yaw = np.empty((A, T, substeps))
    for a in range(A):
        for t in range(T):
            for k in range(substeps):
                alpha = (k + 1) / substeps
                for c in range(2):
                    pos[a, t, k, c] = centers[a, t, c] + alpha * (centers[a, t + 1, c] - centers[a, t, c])
                yaw[a, t, k] = yaws[a, t + 1]
    return pos, yaw


def interpolate(tracks: Tracks, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Track poses at the sub-steps of every interval: centres (A, T, S, 2) [m], yaws (A, T, S) [rad]
    (one compiled pass: it runs once per verified scene)."""
    return _interpolate_kernel(np.ascontiguousarray(tracks.centers, np.float64),
                               np.ascontiguousarray(tracks.yaws, np.float64), int(substeps))
