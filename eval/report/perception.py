"""Perception part of a report, per predictions file: map mAP, motion metrics and (optional) detection.

Map AP and minADE / minFDE / MR / EPA come from `eval.metrics.perception.PerceptionMetrics`. Detection
mAP / NDS by the devkit's `DetectionEval` runs where the records come from the nuScenes converter, their
dataroot holds the dataset version's tables and the predicted tokens are exactly one official split
(`mini_train`, `mini_val`, `train`, `val`); otherwise (the synthetic world, custom splits) detection mAP
comes from the records' GT with the devkit's matching and AP (eval.metrics.detection_ap) and NDS is n/a,
with the reason in the summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eval.config import EvalConfig
from eval.report.sources import PredictionsSource
from vad.data.manifest import RecordStore
from vad.data.record import SceneRecord

# the devkit's split names (nuscenes.utils.splits) per dataset version and records split
DEVKIT_SPLITS = {
    "v1.0-mini": {"train": "mini_train", "val": "mini_val"},
    "v1.0-trainval": {"train": "train", "val": "val"},
}
PERCEPTION_KEYS = ("map_map", "map_ap_divider", "map_ap_ped_crossing", "map_ap_boundary",
                   "motion_minade_car", "motion_minfde_car", "motion_mr_car", "motion_epa_car",
                   "motion_minade_pedestrian", "motion_minfde_pedestrian", "motion_mr_pedestrian",
                   "motion_epa_pedestrian", "det_map", "det_nds", "det_map_gt_classes")


def _devkit_split(store: RecordStore, tokens: set[str]) -> tuple[str | None, str]:
    """(devkit eval set, "") when detection can run, else (None, why not)."""
    m = store.manifest
    if m.source != "nuscenes":
        return None, f"records come from '{m.source}', not from nuScenes tables"
    if store.dataroot is None or not (store.dataroot / m.version).is_dir():
        return None, f"the records' dataroot has no '{m.version}' tables"
    names = DEVKIT_SPLITS.get(m.version)
    if names is None:
        return None, (f"the devkit's DetectionEval knows only the official splits of {sorted(DEVKIT_SPLITS)}, "
                      f"not of '{m.version}'")
    for split, devkit_name in names.items():
        if split in m.splits and set(m.splits[split]) == tokens:
            return devkit_name, ""
    return None, "the predicted samples are not exactly one official split (the devkit needs every sample)"


def detection_metrics(
    store: RecordStore, source: PredictionsSource, metrics: Any, out_dir: Path
) -> tuple[dict[str, float], str]:
    """(det_* numbers, "") or ({}, why they are missing); never raises."""
    eval_set, why = _devkit_split(store, set(source.tokens))
    if eval_set is None:  # mAP from the records' GT with the devkit's matching; NDS needs its tables
        try:
            return metrics.detection_ap(), f"NDS needs the devkit's DetectionEval, which cannot run here: {why}"
        except Exception as e:  # noqa: BLE001 -- never fail a report over one metric
            return {}, f"{why}; the ego-frame detection AP failed: {type(e).__name__}: {e}"
    try:
        from nuscenes import NuScenes

        from eval.metrics.detection import detection_eval

        work = out_dir / "detection" / _slug(source.label)
        path = metrics.write_detection_json(work / "results.json")
        nusc = NuScenes(version=store.manifest.version, dataroot=str(store.dataroot), verbose=False)
        return detection_eval(nusc, path, eval_set, work), ""
    except Exception as e:  # noqa: BLE001 -- the devkit raises anything (AssertionError, KeyError, ...)
        return {}, f"the devkit's DetectionEval failed: {type(e).__name__}: {e}"


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label).strip("_") or "source"


@dataclass
class PerceptionAccumulator:
    """Feeds one predictions file's lines, sample by sample, into the perception metrics."""

    metrics: Any  # eval.metrics.perception.PerceptionMetrics
    problems: list[str] = field(default_factory=list)  # lines that could not be read, with the reason

    @classmethod
    def create(cls, cfg: EvalConfig) -> PerceptionAccumulator:
        from eval.metrics.perception import PerceptionMetrics

        return cls(PerceptionMetrics.from_config(cfg))

    def add(self, source: PredictionsSource, token: str, record: SceneRecord) -> None:
        try:
            self.metrics.add(source.lines[token], record)
        except (ValueError, KeyError, TypeError, IndexError) as e:
            self.problems.append(f"{source.path}: token {token}: {e}")


def perception_summary(
    source: PredictionsSource,
    acc: PerceptionAccumulator,
    store: RecordStore,
    out_dir: Path,
    detection: bool = True,
) -> dict[str, Any]:
    """{key: finite float or None, ..., "na": {key: why}} for one predictions file."""
    out: dict[str, Any] = {}
    na: dict[str, str] = {}
    if all(not line.get("agents") and not line.get("map") for line in source.lines.values()):
        why = "the predictions file holds no perception (no agents, no map: a planner only)"
        return {**{k: None for k in PERCEPTION_KEYS}, "na": {k: why for k in PERCEPTION_KEYS}}
    if acc.problems:
        why = f"{len(acc.problems)} lines could not be scored, e.g. {acc.problems[0]}"
        out.update({k: None for k in PERCEPTION_KEYS})
        na.update({k: why for k in PERCEPTION_KEYS})
        return {**out, "na": na}
    values = acc.metrics.compute()
    if detection:
        det, det_why = detection_metrics(store, source, acc.metrics, out_dir)
        values.update(det)
    else:
        det_why = "skipped (--no-detection)"
    for k, v in values.items():
        out[k] = float(v) if math.isfinite(v) else None
        if out[k] is None:
            na[k] = "no GT (or no matched prediction) of this class in the evaluated samples"
    for k in PERCEPTION_KEYS:
        if k not in out:
            out[k] = None
            na[k] = det_why if k.startswith("det_") else "not computed"
    return {**out, "na": na}
