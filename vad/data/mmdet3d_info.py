"""Reader of one keyframe from an mmdetection3d nuScenes "info v1.1" pickle, moved into the t0 ego frame.

The info file stores boxes in the LiDAR frame (x right, y forward, z up; gravity centre, size (l, w, h), yaw
about z with the length along +x at yaw 0) and per camera `cam2img` (K), `lidar2cam` (the full chain through
the global poses at the two timestamps). Here everything is converted once into the ego frame of the LiDAR
keyframe (x forward, y left, rear axle): boxes via `lidar2ego`, camera-to-ego as lidar2ego @ inv(lidar2cam).
The pickle is read with the restricted unpickler of vad.data.scenarionet (builtins and numpy arrays only).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vad.conventions import BOX_DIM, DETECTION_CLASSES, Box
from vad.data.scenarionet import safe_load_pickle
from vad.data.transforms import apply, wrap_angle, yaw_of


class InfoFormatError(ValueError):
    """The info pickle lacks a field or holds a wrong shape (the message names the file and field)."""


@dataclass
class InfoKeyframe:
    sample_token: str
    camera_names: list[str]  # (N,)
    image_paths: list[Path]  # (N,) absolute
    intrinsics: np.ndarray  # (N, 3, 3) [px]
    cam_to_ego: np.ndarray  # (N, 4, 4) camera -> t0 ego frame
    lidar_to_ego: np.ndarray  # (4, 4)
    ego_to_global: np.ndarray  # (4, 4)
    boxes_lidar: np.ndarray  # (A, 7) x, y, z, l, w, h, yaw in the LiDAR frame, as stored
    boxes: np.ndarray  # (A, 9) vad.conventions.Box in the t0 ego frame
    labels: np.ndarray  # (A,) int64 index into DETECTION_CLASSES, -1 where mmdet3d ignores the class


def _matrix(path: Path, name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise InfoFormatError(f"{path}: field '{name}' has shape {arr.shape}, expected {shape}")
    return arr


def load_info_keyframe(path: str | os.PathLike, index: int = 0) -> InfoKeyframe:
    """Read keyframe `index` of the info pickle at `path`; images are looked up beside the pickle."""
    path = Path(path)
    data = safe_load_pickle(path)
    try:
        categories = data["metainfo"]["categories"]  # name -> mmdet3d label
        info = data["data_list"][index]
        names = list(info["images"])
        cams = [info["images"][n] for n in names]
        l2e = _matrix(path, "lidar_points.lidar2ego", info["lidar_points"]["lidar2ego"], (4, 4))
        e2g = _matrix(path, "ego2global", info["ego2global"], (4, 4))
        ks = np.stack([_matrix(path, f"images.{n}.cam2img", c["cam2img"], (3, 3)) for n, c in zip(names, cams, strict=False)])
        l2c = [_matrix(path, f"images.{n}.lidar2cam", c["lidar2cam"], (4, 4)) for n, c in zip(names, cams, strict=False)]
        inst = info["instances"]
        raw = np.array([i["bbox_3d"] for i in inst], dtype=np.float64).reshape(-1, 7)
        vel = np.array([i["velocity"] for i in inst], dtype=np.float64).reshape(-1, 2)
        mm_labels = [int(i["bbox_label_3d"]) for i in inst]
        image_paths = [path.parent / c["img_path"] for c in cams]
        token = str(info["token"])
    except (KeyError, IndexError, TypeError) as e:
        raise InfoFormatError(f"{path}: field {e} missing or malformed") from e
    by_label = {v: k for k, v in categories.items()}
    labels = np.array([DETECTION_CLASSES.index(by_label[m]) if m in by_label else -1 for m in mm_labels], dtype=np.int64)
    cam_to_ego = np.stack([l2e @ np.linalg.inv(m) for m in l2c])

    boxes = np.zeros((len(raw), BOX_DIM))
    boxes[:, [Box.X, Box.Y, Box.Z]] = apply(l2e, raw[:, :3])
    boxes[:, [Box.L, Box.W, Box.H]] = raw[:, 3:6]
    boxes[:, Box.YAW] = wrap_angle(raw[:, 6] + yaw_of(l2e))
    v3 = np.concatenate([vel, np.zeros((len(vel), 1))], axis=1)
    boxes[:, [Box.VX, Box.VY]] = (v3 @ l2e[:3, :3].T)[:, :2]
    return InfoKeyframe(token, names, image_paths, ks, cam_to_ego, l2e, e2g, raw, boxes, labels)
