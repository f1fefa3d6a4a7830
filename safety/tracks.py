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
    """`cfg`: a FilterConfig (score / mode thresholds, multimodal, static_motion)."""
    T = inp.horizon
    centers, yaws, sizes, agent, prob = [], [], [], [], []
    boxes = np.asarray(inp.agent_boxes, np.float64)
    mask = np.asarray(inp.mode_mask, bool)
    for i in range(inp.num_agents):
        if inp.agent_scores[i] < cfg.agent_score_threshold:
            continue
        box = boxes[i]
        modes = np.flatnonzero(mask[i]) if mask.ndim == 2 and mask.shape[1] else np.zeros(0, int)
        if len(modes) == 0:
            paths, probs = [np.repeat(box[None, :2], T, 0)], [1.0]
        else:
            p = inp.mode_probs[i, modes]
            if cfg.multimodal:
                keep = modes[(p >= cfg.mode_prob_threshold) | (p == p.max())]
            else:
                keep = modes[[int(np.argmax(p))]]
            paths = [inp.mode_trajs[i, k] for k in keep]
            probs = [float(inp.mode_probs[i, k]) for k in keep]
        for path, pr in zip(paths, probs, strict=True):
            c = np.vstack([box[None, :2], np.asarray(path, np.float64)])  # (T+1, 2)
            y = np.empty(T + 1)
            y[0] = box[4]
            d = np.diff(c, axis=0)
            moving = np.linalg.norm(d, axis=1) >= cfg.static_motion
            ang = np.arctan2(d[:, 1], d[:, 0])
            for t in range(T):
                y[t + 1] = ang[t] if moving[t] else y[t]
            centers.append(c)
            yaws.append(y)
            sizes.append(box[2:4])
            agent.append(i)
            prob.append(pr)
    if not centers:
        return Tracks(np.zeros((0, T + 1, 2)), np.zeros((0, T + 1)), np.zeros((0, 2)), np.zeros(0, int), np.zeros(0))
    return Tracks(np.stack(centers), np.stack(yaws), np.stack(sizes), np.asarray(agent), np.asarray(prob))


def interpolate(tracks: Tracks, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Track poses at the sub-steps of every interval: centres (A, T, S, 2) [m], yaws (A, T, S) [rad]."""
    prev, nxt = tracks.centers[:, :-1], tracks.centers[:, 1:]
    alpha = np.arange(1, substeps + 1) / substeps
    pos = prev[:, :, None, :] + alpha[None, None, :, None] * (nxt - prev)[:, :, None, :]
    yaw = np.repeat(tracks.yaws[:, 1:, None], substeps, axis=2)
    return pos, yaw
