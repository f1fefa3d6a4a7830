"""Detection mAP / NDS through the nuScenes devkit: write a results JSON, then run its `DetectionEval`.

Predicted boxes live in each sample's t0 ego frame; the results format wants global boxes: translation
(box centre) and velocity rotated / moved by the sample's `ego_to_global`, size as (w, l, h), rotation as
a (w, x, y, z) quaternion of the global yaw, and an attribute per class (moving / parked / standing /
with rider, by speed) because the devkit scores attributes (mAAE). At most 500 boxes per sample (the
devkit's limit), highest scores kept. `DetectionEval` needs every sample of `eval_set` in the file.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vad.conventions import DETECTION_CLASSES, Box

MAX_BOXES_PER_SAMPLE = 500  # the devkit's limit
MOVING_SPEED = 0.2  # [m/s] attribute "moving" above this speed

_ATTRIBUTES = {  # class -> (moving, static) attribute names
    "car": ("vehicle.moving", "vehicle.parked"),
    "truck": ("vehicle.moving", "vehicle.parked"),
    "bus": ("vehicle.moving", "vehicle.stopped"),
    "trailer": ("vehicle.moving", "vehicle.parked"),
    "construction_vehicle": ("vehicle.moving", "vehicle.parked"),
    "pedestrian": ("pedestrian.moving", "pedestrian.standing"),
    "motorcycle": ("cycle.with_rider", "cycle.without_rider"),
    "bicycle": ("cycle.with_rider", "cycle.without_rider"),
    "barrier": ("", ""),
    "traffic_cone": ("", ""),
}


@dataclass(frozen=True)
class SampleDetections:
    """One sample's predicted boxes, in its t0 ego frame."""

    sample_token: str
    ego_to_global: np.ndarray  # (4, 4) t0 ego frame -> global
    boxes: np.ndarray  # (N, 9) vad.conventions.Box
    scores: np.ndarray  # (N,) confidence in [0, 1]
    labels: np.ndarray  # (N,) DETECTION_CLASSES index


def _yaw_quaternion(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def results_entries(det: SampleDetections) -> list[dict[str, Any]]:
    """The devkit's box dicts of one sample, global frame, best `MAX_BOXES_PER_SAMPLE` by score."""
    boxes = np.asarray(det.boxes, dtype=np.float64).reshape(-1, len(Box))
    scores = np.asarray(det.scores, dtype=np.float64)
    order = np.argsort(-scores, kind="stable")[:MAX_BOXES_PER_SAMPLE]
    pose = np.asarray(det.ego_to_global, dtype=np.float64)
    rot = pose[:3, :3]
    ego_yaw = math.atan2(rot[1, 0], rot[0, 0])
    out = []
    for i in order:
        b = boxes[i]
        name = DETECTION_CLASSES[int(det.labels[i])]
        centre = rot @ b[[Box.X, Box.Y, Box.Z]] + pose[:3, 3]
        vel = rot[:2, :2] @ b[[Box.VX, Box.VY]]
        moving, static = _ATTRIBUTES[name]
        out.append(
            {
                "sample_token": det.sample_token,
                "translation": centre.tolist(),
                "size": [float(b[Box.W]), float(b[Box.L]), float(b[Box.H])],
                "rotation": _yaw_quaternion(ego_yaw + float(b[Box.YAW])),
                "velocity": vel.tolist(),
                "detection_name": name,
                "detection_score": float(np.clip(scores[i], 0.0, 1.0)),
                "attribute_name": moving if np.hypot(*vel) > MOVING_SPEED else static,
            }
        )
    return out


def write_results_json(path: str | os.PathLike, detections: Iterable[SampleDetections]) -> Path:
    """Write the nuScenes detection results JSON (camera-only meta) atomically; returns the path."""
    path = Path(path)
    results = {d.sample_token: results_entries(d) for d in detections}
    meta = {
        "use_camera": True,
        "use_lidar": False,
        "use_radar": False,
        "use_map": False,
        "use_external": False,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps({"meta": meta, "results": results}))
    os.replace(tmp, path)
    return path


def detection_eval(
    nusc: Any,
    results_path: str | os.PathLike,
    eval_set: str,
    output_dir: str | os.PathLike,
    config_name: str = "detection_cvpr_2019",
) -> dict[str, float]:
    """Run the devkit's DetectionEval; {det_map, det_nds, det_ap_<class>, det_<tp error>[_<class>]}.

    The mean TP errors count a class without GT as error 1 (the devkit's rule), so on a small data set
    the per-class errors (`det_trans_err_car`, ...) are the informative ones.

    nusc: a `nuscenes.NuScenes`; eval_set: a split name the devkit knows, e.g. "mini_val", "val".
    """
    from nuscenes.eval.common.config import config_factory
    from nuscenes.eval.detection.evaluate import DetectionEval

    evaluator = DetectionEval(
        nusc, config_factory(config_name), str(results_path), eval_set, str(output_dir), verbose=False
    )
    summary = evaluator.main(plot_examples=0, render_curves=False)
    out = {"det_map": float(summary["mean_ap"]), "det_nds": float(summary["nd_score"])}
    out.update({f"det_ap_{k}": float(v) for k, v in summary["mean_dist_aps"].items()})
    out.update({f"det_{k}": float(v) for k, v in summary["tp_errors"].items()})
    for cls, errors in summary["label_tp_errors"].items():
        out.update({f"det_{k}_{cls}": float(v) for k, v in errors.items()})
    return out
