"""Planners that need no training: constant velocity and constant turn rate from the ego's own past, and
the ego-status velocity held (what a model with `plan_prior = "constant_velocity"` plans before training),
and the ego status's speed, acceleration and yaw rate held (CTRA: what the ego status alone can tell).

Each writes a predictions file (docs/predictions_format.md) with an empty scene, so `vad eval` scores it like
any model and `vad filter` can filter it (against the GT scene, via eval.oracle). The velocity and turn
rate come from the last history steps (rear-axle positions at t = -T_h..-1 and the origin at t0).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from vad.conventions import DT, T_FUTURE
from vad.infer.export import ego_state

PLANNERS = ("constant_velocity", "constant_turn_rate", "status_velocity", "status_ctra")


def _track(history: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Valid history positions then the t0 origin, oldest first: (n, 2) [m]."""
    pts = np.asarray(history, np.float64)[np.asarray(mask, bool)]
    return np.vstack([pts, np.zeros((1, 2))])


def constant_velocity(history: np.ndarray, mask: np.ndarray, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    """(steps, 2) [m]: the last history step's velocity held. A stopped (or history-less) ego stays put."""
    track = _track(history, mask)
    if len(track) < 2:
        return np.zeros((steps, 2))
    v = (track[-1] - track[-2]) / dt
    return np.arange(1, steps + 1)[:, None] * dt * v[None]


def constant_turn_rate(history: np.ndarray, mask: np.ndarray, steps: int = T_FUTURE, dt: float = DT) -> np.ndarray:
    """(steps, 2) [m]: speed and turn rate of the last two history steps held (a circular arc)."""
    track = _track(history, mask)
    if len(track) < 3:
        return constant_velocity(history, mask, steps, dt)
    d1, d2 = track[-2] - track[-3], track[-1] - track[-2]
    speed = np.linalg.norm(d2) / dt
    if speed < 0.2 or np.linalg.norm(d1) < 1e-3:
        return constant_velocity(history, mask, steps, dt)
    chord_dir = np.arctan2(d2[1], d2[0])  # direction of the last chord (t = -1 -> 0)
    rate = np.arctan2(np.cross(d1, d2), np.dot(d1, d2)) / dt  # [rad/s] turn between successive chords
    out = np.zeros((steps, 2))
    pos = np.zeros(2)
    for k in range(1, steps + 1):  # equal chords, each turned by rate * dt: exact on a circle
        ang = chord_dir + rate * dt * k
        pos = pos + speed * dt * np.array([np.cos(ang), np.sin(ang)])
        out[k - 1] = pos
    return out


def status_velocity(ego_status: np.ndarray) -> np.ndarray:
    """(T_f, 2) [m]: the t0 ego-status velocity (vx, vy; vad.conventions.EgoStatus) held."""
    return _kinematic(ego_status, "constant_velocity")


def status_ctra(ego_status: np.ndarray) -> np.ndarray:
    """(T_f, 2) [m]: constant turn rate and acceleration from the t0 ego status (speed never below zero)."""
    return _kinematic(ego_status, "ctra")


def _kinematic(ego_status: np.ndarray, kind: str) -> np.ndarray:
    """The planning head's kinematic prior (vad.model.kinematic_prior), for one status, in float64."""
    import torch

    from vad.model.kinematic_prior import prior_plan

    st = torch.as_tensor(np.asarray(ego_status, np.float64))[None]
    return prior_plan(st, kind)[0].numpy()


def plan_of(planner: str, history: np.ndarray, mask: np.ndarray, ego_status: np.ndarray | None = None
            ) -> np.ndarray:
    if planner == "constant_velocity":
        return constant_velocity(history, mask)
    if planner == "constant_turn_rate":
        return constant_turn_rate(history, mask)
    if planner in ("status_velocity", "status_ctra"):
        if ego_status is None:
            raise ValueError(f"the '{planner}' planner needs the ego status")
        return status_velocity(ego_status) if planner == "status_velocity" else status_ctra(ego_status)
    raise ValueError(f"unknown baseline planner '{planner}' (valid: {', '.join(PLANNERS)})")


def baseline_line(record: Any, planner: str) -> dict[str, Any]:
    """One predictions-file line for a scene record (vad.data.record.SceneRecord)."""
    plan = plan_of(planner, record.ego_history, record.ego_history_mask, record.ego_status)
    return {
        "token": record.sample_token,
        "scene_token": record.scene_token,
        "dt": DT,
        "command": int(record.command),
        "ego": ego_state(record.ego_status),
        "plan": np.round(plan, 4).tolist(),
        "plans": {},
        "agents": [],
        "map": [],
        "source": {"planner": planner},
    }


def write_baseline_predictions(records_dir: str | Path, split: str, planner: str, out_path: str | Path) -> int:
    """Write the planner's predictions file for every sample of the split; returns the number of lines."""
    from vad.data.manifest import RecordStore

    store = RecordStore(records_dir)
    tokens = store.tokens(split)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        for token in tokens:
            f.write(json.dumps(baseline_line(store.load(token), planner)) + "\n")
    os.replace(tmp, out_path)
    return len(tokens)
