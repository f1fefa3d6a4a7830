"""Ego status at a keyframe (velocity, acceleration, yaw rate in the t0 ego frame; vad.conventions.EgoStatus).

From the CAN bus expansion (`pose` messages: `vel`, `accel`, `rotation_rate` already in the ego frame) where
the dataset has it and the scene is covered, else by finite differences of the ego poses of the reference
sensor's sample_data chain (20 Hz sweeps on real nuScenes, the keyframes where a dataset has no sweeps).
"""

from __future__ import annotations

import bisect
import os
from pathlib import Path

import numpy as np

from vad.conventions import EGO_STATUS_DIM, EgoStatus
from vad.data.transforms import apply, invert, wrap_angle, yaw_of

CAN_MAX_GAP_S = 0.1  # [s] a CAN pose message farther than this from the keyframe is not used


def status_from_poses(
    ego_to_global: np.ndarray, prev: tuple[np.ndarray, float] | None, nxt: tuple[np.ndarray, float] | None
) -> np.ndarray:
    """(5,) status at t0 from neighbouring poses: (ego_to_global (4, 4), time offset [s] from t0) or None.

    Central differences where both neighbours exist, one-sided where one does, zeros where none does;
    acceleration needs both neighbours (zero otherwise).
    """
    out = np.zeros(EGO_STATUS_DIM)
    g2e = invert(ego_to_global)

    def local(nb: tuple[np.ndarray, float]) -> tuple[float, np.ndarray, float]:
        m = g2e @ nb[0]
        return float(nb[1]), apply(m, np.zeros(3))[:2], yaw_of(m)

    # (time [s], position [m], yaw [rad]) in the t0 ego frame, in time order
    samples = [local(prev)] if prev is not None else []
    samples.append((0.0, np.zeros(2), 0.0))
    samples += [local(nxt)] if nxt is not None else []
    if len(samples) < 2 or samples[-1][0] <= samples[0][0]:
        return out
    (t_a, p_a, y_a), (t_b, p_b, y_b) = samples[0], samples[-1]
    out[EgoStatus.VX], out[EgoStatus.VY] = (p_b - p_a) / (t_b - t_a)
    out[EgoStatus.YAW_RATE] = wrap_angle(y_b - y_a) / (t_b - t_a)
    if len(samples) == 3:
        (t0, p0, _), (t1, p1, _), (t2, p2, _) = samples
        if t1 > t0 and t2 > t1:
            acc = ((p2 - p1) / (t2 - t1) - (p1 - p0) / (t1 - t0)) / (0.5 * (t2 - t0))
            out[EgoStatus.AX], out[EgoStatus.AY] = acc
    return out


class CanBusStatus:
    """Ego status from the CAN bus expansion (`DATAROOT/can_bus/`), where present."""

    def __init__(self, dataroot: str | os.PathLike):
        from nuscenes.can_bus.can_bus_api import NuScenesCanBus  # optional expansion, only where present

        self.api = NuScenesCanBus(dataroot=str(dataroot))
        self._cache: dict[str, tuple[list[int], list[dict]] | None] = {}

    @staticmethod
    def available(dataroot: str | os.PathLike) -> bool:
        return (Path(dataroot) / "can_bus").is_dir()

    def status(self, scene_name: str, timestamp_us: int) -> np.ndarray | None:
        """(5,) status at `timestamp_us`, or None where the scene has no CAN data near that time."""
        if scene_name not in self._cache:
            try:
                msgs = self.api.get_messages(scene_name, "pose", print_warnings=False)
                msgs = sorted(msgs, key=lambda m: m["utime"])
                self._cache[scene_name] = ([m["utime"] for m in msgs], msgs) if msgs else None
            except Exception:  # the devkit raises a bare Exception for blacklisted scenes; files may be absent
                self._cache[scene_name] = None
        entry = self._cache[scene_name]
        if entry is None:
            return None
        times, msgs = entry
        i = bisect.bisect_left(times, timestamp_us)
        cands = [j for j in (i - 1, i) if 0 <= j < len(times)]
        j = min(cands, key=lambda k: abs(times[k] - timestamp_us))
        if abs(times[j] - timestamp_us) > CAN_MAX_GAP_S * 1e6:
            return None
        m = msgs[j]
        out = np.zeros(EGO_STATUS_DIM)
        out[EgoStatus.VX], out[EgoStatus.VY] = m["vel"][0], m["vel"][1]
        out[EgoStatus.AX], out[EgoStatus.AY] = m["accel"][0], m["accel"][1]
        out[EgoStatus.YAW_RATE] = m["rotation_rate"][2]
        return out
