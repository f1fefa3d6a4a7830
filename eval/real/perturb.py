"""Raw plans for the real-scene bench: the expert (GT) trajectory as is, shifted sideways, or re-timed.

All plans are (T, 2) [m] rear-axle waypoints at t = 1..T in the t0 ego frame. Perturbations are seeded per
keyframe (`keyframe_rng(seed, token)`), so a rerun draws the same offsets whatever keyframes it covers.
"""

from __future__ import annotations

import zlib

import numpy as np

from safety.poses import headings

LATERAL_RANGE = (0.5, 2.0)  # [m] |offset| reached at the last waypoint, either side
LATERAL_FULL_PATH = 10.0  # [m] a plan shorter than this gets the offset scaled down (a car cannot crab sideways)
SPEED_RANGE = (0.6, 1.4)  # factor on the distance travelled by every waypoint


def keyframe_rng(seed: int, token: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), zlib.crc32(token.encode("utf-8"))])


def expert_plan(future: np.ndarray, mask: np.ndarray, dt: float) -> np.ndarray:
    """(T, 2) [m]: the GT ego future; steps past the last annotated one continue at its velocity.

    With no annotated step at all the ego stays at the origin.
    """
    fut = np.asarray(future, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    out = fut.copy()
    prev, vel = np.zeros(2), np.zeros(2)
    for t in range(len(out)):
        if mask[t] and np.all(np.isfinite(fut[t])):
            vel = (fut[t] - prev) / dt
            prev = fut[t]
        else:
            prev = prev + vel * dt
            out[t] = prev
    return out


def lateral_offset(plan: np.ndarray, offset: float) -> np.ndarray:
    """Shift waypoint t by offset * t / T [m] to the left of the path (negative = right): a smooth drift.

    The offset shrinks with the path length below LATERAL_FULL_PATH (none at all for a standing ego), so
    the drift stays drivable: a lateral move needs forward motion.
    """
    plan = np.asarray(plan, dtype=np.float64)
    yaw = headings(plan)
    normal = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)  # (T, 2) left of the heading
    length = float(np.linalg.norm(np.diff(np.vstack([np.zeros((1, 2)), plan]), axis=0), axis=1).sum())
    ramp = np.arange(1, len(plan) + 1) / len(plan) * min(1.0, length / LATERAL_FULL_PATH)
    return plan + (offset * ramp)[:, None] * normal


def speed_scale(plan: np.ndarray, factor: float) -> np.ndarray:
    """The same path, every waypoint at `factor` x its distance along it (past the end: straight on)."""
    plan = np.asarray(plan, dtype=np.float64)
    path = np.vstack([np.zeros((1, 2)), plan])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])  # (T + 1,) [m] arc length of each point
    target = factor * s[1:]
    if s[-1] < 1e-6:
        return plan.copy()
    last_dir = path[-1] - path[-2] if seg[-1] > 1e-6 else path[-1] - path[0]
    last_dir = last_dir / max(np.linalg.norm(last_dir), 1e-9)
    out = np.empty_like(plan)
    for k, st in enumerate(target):
        if st >= s[-1]:
            out[k] = path[-1] + (st - s[-1]) * last_dir
        else:
            i = int(np.searchsorted(s, st, side="right") - 1)
            i = min(max(i, 0), len(seg) - 1)
            w = 0.0 if seg[i] < 1e-9 else (st - s[i]) / seg[i]
            out[k] = path[i] + w * (path[i + 1] - path[i])
    return out


def perturbed_experts(expert: np.ndarray, rng: np.random.Generator) -> dict[str, tuple[np.ndarray, float]]:
    """{"expert_lateral": (plan, offset [m]), "expert_speed": (plan, factor)}; one draw of each."""
    mag = rng.uniform(*LATERAL_RANGE)
    offset = float(mag if rng.random() < 0.5 else -mag)
    factor = float(rng.uniform(*SPEED_RANGE))
    return {"expert_lateral": (lateral_offset(expert, offset), offset),
            "expert_speed": (speed_scale(expert, factor), factor)}
