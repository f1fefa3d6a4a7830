"""Ego status at a keyframe (velocity, acceleration, yaw rate in the t0 ego frame; vad.conventions.EgoStatus).

From the CAN bus expansion (`DATAROOT/can_bus/{scene}_pose.json`: `vel`, `accel`, `rotation_rate` already in
the ego frame, as the vehicle measured them at that instant) where the dataset has it and the scene is
covered, else by backward differences of the ego poses of the reference sensor's sample_data chain (20 Hz
sweeps on real nuScenes, the keyframes where a dataset has no sweeps). Never from later poses: the status is
what the car knows at t0.
"""

from __future__ import annotations

import bisect
import json
import math
import os
from pathlib import Path

import numpy as np

from vad.conventions import EGO_STATUS_DIM, EgoStatus
from vad.data.transforms import apply, invert, wrap_angle, yaw_of

CAN_MAX_GAP_S = 0.1  # [s] a CAN pose message farther than this from the keyframe is not used


def status_from_poses(
    ego_to_global: np.ndarray, prev: tuple[np.ndarray, float] | None, prev2: tuple[np.ndarray, float] | None
) -> np.ndarray:
    """(5,) status at t0 from the two previous poses: (ego_to_global (4, 4), time offset [s] from t0, < 0) or None.

    Causal: backward differences only, so the status never carries the future the planner is asked for (a
    dataset with keyframes only would otherwise hand it the next waypoint). Velocity and yaw rate from the
    previous pose; acceleration from both (the second backward difference; zero without both); zeros at a
    scene's first frame.
    """
    out = np.zeros(EGO_STATUS_DIM)
    g2e = invert(ego_to_global)

    def local(nb: tuple[np.ndarray, float]) -> tuple[float, np.ndarray, float]:
        m = g2e @ nb[0]
        return float(nb[1]), apply(m, np.zeros(3))[:2], yaw_of(m)

    if prev is None or not prev[1] < 0.0:
        return out
    t1, p1, y1 = local(prev)
    out[EgoStatus.VX], out[EgoStatus.VY] = -p1 / -t1
    out[EgoStatus.YAW_RATE] = wrap_angle(-y1) / -t1
    if prev2 is not None and prev2[1] < t1:
        t2, p2, _ = local(prev2)
        acc = (-p1 / -t1 - (p1 - p2) / (t1 - t2)) / (0.5 * -t2)
        out[EgoStatus.AX], out[EgoStatus.AY] = acc
    return out


class CanFormatError(ValueError):
    """A CAN bus file that is not what the nuScenes expansion writes; names the file and the field."""


def _vector(path: Path, i: int, msg: dict, key: str) -> list[float]:
    v = msg.get(key)
    if not isinstance(v, list) or len(v) < 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
        raise CanFormatError(f"{path}: message {i}: field '{key}' must be a list of 3 finite numbers, got {v!r}")
    return v


class CanBusStatus:
    """Ego status from the CAN bus expansion: `DATAROOT/can_bus/{scene name}_pose.json`, where present.

    Read directly (the devkit's API accepts only `scene-NNNN` names; the files are the same), validated, and
    taken from the last `pose` message at or before the keyframe, within CAN_MAX_GAP_S: causal, as the
    vehicle knew it. A scene without a file is not covered (None, the caller differentiates poses).
    """

    def __init__(self, dataroot: str | os.PathLike):
        self.can_dir = Path(dataroot) / "can_bus"
        self._cache: dict[str, tuple[list[int], np.ndarray] | None] = {}

    @staticmethod
    def available(dataroot: str | os.PathLike) -> bool:
        return (Path(dataroot) / "can_bus").is_dir()

    def _load(self, scene_name: str) -> tuple[list[int], np.ndarray] | None:
        path = self.can_dir / f"{scene_name}_pose.json"
        if not path.is_file():
            return None
        try:
            msgs = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise CanFormatError(f"{path}: not a readable JSON file ({e})") from e
        if not isinstance(msgs, list):
            raise CanFormatError(f"{path}: expected a list of pose messages, got {type(msgs).__name__}")
        rows = []
        for i, m in enumerate(msgs):
            if not isinstance(m, dict) or not isinstance(m.get("utime"), int):
                raise CanFormatError(f"{path}: message {i}: field 'utime' (integer microseconds) missing")
            vel, acc, rate = (_vector(path, i, m, k) for k in ("vel", "accel", "rotation_rate"))
            rows.append((m["utime"], vel[0], vel[1], acc[0], acc[1], rate[2]))
        if not rows:
            return None
        rows.sort()
        table = np.asarray(rows, np.float64)
        return [r[0] for r in rows], table[:, 1:]

    def status(self, scene_name: str, timestamp_us: int) -> np.ndarray | None:
        """(5,) status at `timestamp_us`, or None where the scene has no CAN data shortly before that time."""
        if scene_name not in self._cache:
            self._cache[scene_name] = self._load(scene_name)
        entry = self._cache[scene_name]
        if entry is None:
            return None
        times, table = entry
        j = bisect.bisect_right(times, timestamp_us) - 1  # the last message at or before the keyframe
        if j < 0 or timestamp_us - times[j] > CAN_MAX_GAP_S * 1e6:
            return None
        out = np.zeros(EGO_STATUS_DIM)
        out[[EgoStatus.VX, EgoStatus.VY, EgoStatus.AX, EgoStatus.AY, EgoStatus.YAW_RATE]] = table[j]
        return out
