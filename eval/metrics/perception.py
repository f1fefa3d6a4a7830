"""Perception metrics over a predictions file: one line (docs/predictions_format.md) and its scene record at a time.

`PerceptionMetrics.add(line, record)` feeds the map AP (eval.metrics.map_ap), the motion metrics
(eval.metrics.motion) and the detections for the nuScenes results JSON (eval.metrics.detection) from one
predictions-file line (a dict) and the GT of the same sample (a vad.data.record.SceneRecord, or anything with
its fields). `compute()` returns the map and motion numbers; `write_detection_json(path)` the file that
`detection_eval` scores.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eval.config import EvalConfig
from eval.metrics.detection import SampleDetections, write_results_json
from eval.metrics.map_ap import MapAP
from eval.metrics.motion import MotionMetrics
from vad.conventions import BOX_DIM, DETECTION_CLASSES, MAP_CLASS_NAMES


@dataclass(frozen=True)
class PredictedScene:
    """The perception part of one predictions-file line, as arrays."""

    boxes: np.ndarray  # (N, 9) vad.conventions.Box
    scores: np.ndarray  # (N,)
    labels: np.ndarray  # (N,) DETECTION_CLASSES index
    trajs: np.ndarray  # (N, K, T, 2) [m] box centres per mode
    map_points: np.ndarray  # (M, P, 2) [m]
    map_scores: np.ndarray  # (M,)
    map_labels: np.ndarray  # (M,) vad.conventions.MapClass


def _index(names: tuple[str, ...], name: Any, where: str) -> int:
    if name not in names:
        raise ValueError(f"{where}: unknown label {name!r}; valid: {list(names)}")
    return names.index(name)


def parse_line(line: dict, horizon: int) -> PredictedScene:
    """Arrays from one predictions-file line; ValueError names the token and the field."""
    tok = line.get("token", "?")
    agents, maps = line.get("agents", []), line.get("map", [])
    n = len(agents)
    boxes, trajs = np.zeros((n, BOX_DIM)), []
    for i, a in enumerate(agents):
        where = f"line {tok}: agents[{i}]"
        if "box3d" in a:
            boxes[i] = np.asarray(a["box3d"], dtype=np.float64)
        else:  # a BEV box only: x, y, length, width, yaw
            x, y, ln, w, yaw = np.asarray(a["box"], dtype=np.float64)
            boxes[i, [0, 1, 3, 4, 6]] = x, y, ln, w, yaw
        modes = a.get("modes", [])
        if not modes:
            raise ValueError(f"{where}: field 'modes' is empty")
        trajs.append([np.asarray(m["traj"], dtype=np.float64).reshape(horizon, 2) for m in modes])
    k = max((len(t) for t in trajs), default=1)
    traj_arr = np.zeros((n, k, horizon, 2))
    for i, t in enumerate(trajs):
        traj_arr[i] = np.stack(
            t + [t[-1]] * (k - len(t))
        )  # pad with a repeated mode: min over modes unchanged
    return PredictedScene(
        boxes=boxes,
        scores=np.array([float(a["score"]) for a in agents]),
        labels=np.array(
            [_index(DETECTION_CLASSES, a["label"], f"line {tok}: agents") for a in agents], np.int64
        ),
        trajs=traj_arr,
        map_points=np.array([np.asarray(m["points"], dtype=np.float64) for m in maps]).reshape(
            len(maps), -1, 2
        ),
        map_scores=np.array([float(m["score"]) for m in maps]),
        map_labels=np.array(
            [_index(MAP_CLASS_NAMES, m["label"], f"line {tok}: map") for m in maps], np.int64
        ),
    )


@dataclass
class PerceptionMetrics:
    map_ap: MapAP = field(default_factory=MapAP)
    motion: MotionMetrics = field(default_factory=MotionMetrics)
    detections: list[SampleDetections] = field(default_factory=list)
    ground_truth: list[tuple[str, np.ndarray, np.ndarray]] = field(default_factory=list)  # (token, boxes, labels)

    @classmethod
    def from_config(cls, cfg: EvalConfig) -> PerceptionMetrics:
        return cls(
            MapAP(cfg.map_thresholds, cfg.map_sample_points),
            MotionMetrics(
                cfg.motion_match_distance,
                cfg.motion_miss_threshold,
                cfg.motion_fp_weight,
                cfg.motion_score_threshold,
            ),
        )

    def add(self, line: dict, record: Any) -> None:
        horizon = int(np.shape(record.agent_future)[1]) if np.ndim(record.agent_future) == 3 else 6
        pred = parse_line(line, horizon)
        self.map_ap.add(
            pred.map_points, pred.map_scores, pred.map_labels, record.map_points, record.map_labels
        )
        self.motion.add(
            pred.boxes[:, :2],
            pred.labels,
            pred.scores,
            pred.trajs,
            np.asarray(record.boxes)[:, :2],
            record.labels,
            record.agent_future,
            record.agent_future_mask,
        )
        self.detections.append(
            SampleDetections(record.sample_token, record.ego_to_global, pred.boxes, pred.scores, pred.labels)
        )
        self.ground_truth.append((record.sample_token, np.asarray(record.boxes), np.asarray(record.labels)))

    def compute(self) -> dict[str, float]:
        return {**self.map_ap.compute(), **self.motion.compute()}

    def detection_ap(self) -> dict[str, float]:
        """Detection mAP from the records' GT (eval.metrics.detection_ap), for any split."""
        from eval.metrics.detection_ap import detection_ap

        return detection_ap(((d.sample_token, d.boxes, d.labels, d.scores) for d in self.detections), self.ground_truth)

    def write_detection_json(self, path: str | os.PathLike) -> Path:
        return write_results_json(path, self.detections)
