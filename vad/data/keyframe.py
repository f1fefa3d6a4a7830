"""One nuScenes keyframe -> one `SceneRecord` in its t0 ego frame, read through the devkit.

The t0 ego frame is the ego pose of the keyframe's reference sensor (LIDAR_TOP where present, as VAD does,
else CAM_FRONT): the nuScenes `ego_pose` frame, x forward, y left, z up, rear-axle origin.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vad.conventions import (
    BOX_DIM,
    DETECTION_CLASSES,
    T_FUTURE,
    T_HISTORY,
    X_RANGE,
    Y_RANGE,
    Box,
    command_from_future,
)
from vad.data.ego_motion import CanBusStatus, status_from_poses
from vad.data.map_polylines import MapIndex
from vad.data.nuscenes_source import DatasetError, OpenDataset
from vad.data.record import SceneRecord
from vad.data.transforms import apply, invert, pose_matrix, yaw_of

# VAD's camera order
CAMERAS = ("CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_FRONT_LEFT", "CAM_BACK", "CAM_BACK_LEFT", "CAM_BACK_RIGHT")
REFERENCE_CHANNELS = ("LIDAR_TOP", "CAM_FRONT")


@dataclass(frozen=True)
class ConvertOptions:
    min_points: int = 0  # keep boxes with num_lidar_pts + num_radar_pts >= this (VAD's valid_flag is 1)
    use_can_bus: bool = True  # ego status from the CAN bus expansion where DATAROOT/can_bus exists
    images: bool = True  # record the six cameras (False: records without images)


class KeyframeConverter:
    """Converts keyframes of one opened dataset; builds each map's index on first use."""

    def __init__(self, ds: OpenDataset, options: ConvertOptions = ConvertOptions()):
        self.ds = ds
        self.nusc = ds.nusc
        self.options = options
        self._maps: dict[str, MapIndex] = {}
        use_can = options.use_can_bus and CanBusStatus.available(ds.dataroot)
        self.can = CanBusStatus(ds.dataroot) if use_can else None
        self._det_name = _detection_name_fn()

    # --- poses ---------------------------------------------------------------------------------------
    def _reference_sd(self, sample: dict) -> dict:
        for ch in REFERENCE_CHANNELS:
            if ch in sample["data"]:
                return self.nusc.get("sample_data", sample["data"][ch])
        raise DatasetError(f"sample {sample['token']}: none of the channels {REFERENCE_CHANNELS} is recorded")

    def _pose_of_sd(self, sd: dict) -> np.ndarray:
        ep = self.nusc.get("ego_pose", sd["ego_pose_token"])
        return pose_matrix(ep["translation"], ep["rotation"])

    def ego_to_global(self, sample: dict) -> np.ndarray:
        return self._pose_of_sd(self._reference_sd(sample))

    def _chain(self, sample: dict, key: str, n: int) -> list[dict | None]:
        out, s = [], sample
        for _ in range(n):
            s = self.nusc.get("sample", s[key]) if s is not None and s[key] else None
            out.append(s)
        return out

    def _status(self, sample: dict, scene: dict, e2g: np.ndarray) -> np.ndarray:
        if self.can is not None:
            st = self.can.status(scene["name"], sample["timestamp"])
            if st is not None:
                return st
        sd = self._reference_sd(sample)
        nbs: list[tuple[np.ndarray, float] | None] = []
        cur = sd
        for _ in range(2):  # the two previous sample_data of the reference sensor (causal differences)
            cur = self.nusc.get("sample_data", cur["prev"]) if cur is not None and cur["prev"] else None
            nbs.append(None if cur is None else (self._pose_of_sd(cur), (cur["timestamp"] - sd["timestamp"]) * 1e-6))
        return status_from_poses(e2g, nbs[0], nbs[1])

    # --- the record ----------------------------------------------------------------------------------
    def convert(self, sample_token: str) -> SceneRecord:
        nusc = self.nusc
        sample = nusc.get("sample", sample_token)
        scene = nusc.get("scene", sample["scene_token"])
        e2g = self.ego_to_global(sample)
        g2e = invert(e2g)

        past = self._chain(sample, "prev", T_HISTORY)[::-1]  # oldest first
        future = self._chain(sample, "next", T_FUTURE)
        ego_history, ego_history_mask = self._ego_positions(past, g2e)
        ego_future, ego_future_mask = self._ego_positions(future, g2e)
        valid = np.flatnonzero(ego_future_mask)
        command = command_from_future(float(ego_future[valid[-1], 1])) if len(valid) else command_from_future(0.0)

        boxes, labels, inst, fut, fut_mask = self._agents(sample, future, g2e)
        location = nusc.get("log", scene["log_token"])["location"]
        if location not in self._maps:
            self._maps[location] = MapIndex(self.ds.maps[location])
        map_points, map_labels = self._maps[location].polylines(e2g)

        cams = self._cameras(sample, g2e) if self.options.images else ([], [], [], [], [])
        return SceneRecord(
            sample_token=sample_token,
            scene_token=scene["token"],
            scene_name=scene["name"],
            prev_token=sample["prev"],
            next_token=sample["next"],
            timestamp=int(sample["timestamp"]),
            camera_names=cams[0],
            image_paths=cams[1],
            image_sizes=np.array(cams[2], dtype=np.int64).reshape(-1, 2),
            intrinsics=np.array(cams[3], dtype=np.float64).reshape(-1, 3, 3),
            cam_to_ego=np.array(cams[4], dtype=np.float64).reshape(-1, 4, 4),
            ego_to_global=e2g,
            ego_status=self._status(sample, scene, e2g),
            command=int(command),
            ego_history=ego_history,
            ego_history_mask=ego_history_mask,
            ego_future=ego_future,
            ego_future_mask=ego_future_mask,
            boxes=boxes,
            labels=labels,
            instance_tokens=inst,
            agent_future=fut,
            agent_future_mask=fut_mask,
            map_points=map_points,
            map_labels=map_labels,
            extra={
                "location": location,
                "scene_description": scene.get("description", ""),
                "hazards": hazard_tags(scene.get("description", "")),
            },
        )

    def _ego_positions(self, samples: list[dict | None], g2e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.zeros((len(samples), 2))
        mask = np.zeros(len(samples), dtype=bool)
        for i, s in enumerate(samples):
            if s is not None:
                pts[i] = apply(g2e @ self.ego_to_global(s), np.zeros(3))[:2]
                mask[i] = True
        return pts, mask

    def _agents(self, sample: dict, future: list[dict | None], g2e: np.ndarray):
        nusc = self.nusc
        fut_by_inst = [self._annotations_by_instance(s) for s in future]  # (T_f,) instance -> annotation
        boxes, labels, inst, fut, fut_mask = [], [], [], [], []
        for tok in sample["anns"]:
            ann = nusc.get("sample_annotation", tok)
            name = self._det_name(ann["category_name"])
            if name is None:
                continue
            if ann.get("num_lidar_pts", 0) + ann.get("num_radar_pts", 0) < self.options.min_points:
                continue
            m = g2e @ pose_matrix(ann["translation"], ann["rotation"])
            x, y, z = m[:3, 3]
            if not (X_RANGE[0] <= x <= X_RANGE[1] and Y_RANGE[0] <= y <= Y_RANGE[1]):
                continue
            vel = np.nan_to_num(np.asarray(nusc.box_velocity(tok), dtype=np.float64)[:3], nan=0.0)
            vel = g2e[:3, :3] @ vel
            w, length, h = ann["size"]  # nuScenes size is (w, l, h)
            b = np.zeros(BOX_DIM)
            b[[Box.X, Box.Y, Box.Z, Box.L, Box.W, Box.H, Box.YAW, Box.VX, Box.VY]] = (
                x, y, z, length, w, h, yaw_of(m), vel[0], vel[1]
            )  # fmt: skip
            f = np.zeros((T_FUTURE, 2))
            fm = np.zeros(T_FUTURE, dtype=bool)
            for k, anns in enumerate(fut_by_inst):
                a = anns.get(ann["instance_token"])
                if a is None:
                    break  # the track ends (or has a gap): later steps are not trusted either
                f[k] = apply(g2e, np.asarray(a["translation"]))[:2]
                fm[k] = True
            boxes.append(b), labels.append(DETECTION_CLASSES.index(name)), inst.append(ann["instance_token"])
            fut.append(f), fut_mask.append(fm)
        return (
            np.array(boxes).reshape(-1, BOX_DIM),
            np.array(labels, dtype=np.int64),
            inst,
            np.array(fut).reshape(-1, T_FUTURE, 2),
            np.array(fut_mask, dtype=bool).reshape(-1, T_FUTURE),
        )

    def _annotations_by_instance(self, sample: dict | None) -> dict[str, dict]:
        if sample is None:
            return {}
        anns = (self.nusc.get("sample_annotation", t) for t in sample["anns"])
        return {a["instance_token"]: a for a in anns}

    def _cameras(self, sample: dict, g2e: np.ndarray):
        names, paths, sizes, ks, c2e = [], [], [], [], []
        for cam in CAMERAS:
            if cam not in sample["data"]:
                continue
            sd = self.nusc.get("sample_data", sample["data"][cam])
            path = Path(self.ds.dataroot) / sd["filename"]
            if not path.is_file():
                raise DatasetError(f"{path}: image of {cam} for sample {sample['token']} missing")
            cs = self.nusc.get("calibrated_sensor", sd["calibrated_sensor_token"])
            # camera -> ego at the camera's timestamp -> global -> the t0 ego frame
            c2e.append(g2e @ self._pose_of_sd(sd) @ pose_matrix(cs["translation"], cs["rotation"]))
            ks.append(cs["camera_intrinsic"])
            sizes.append((sd["width"], sd["height"]))
            names.append(cam)
            paths.append(sd["filename"])
        return names, paths, sizes, ks, c2e


def hazard_tags(description: str) -> list[str]:
    """Hazard tags of a scene description "hazards: cut_in, lead_brake; route: ..." (the synthetic world's)."""
    m = re.search(r"hazards:\s*([^;]*)", description)
    if m is None:
        return []
    return [t.strip() for t in m.group(1).split(",") if t.strip() and t.strip() != "none"]


def _detection_name_fn():
    from nuscenes.eval.detection.utils import category_to_detection_name

    return category_to_detection_name
