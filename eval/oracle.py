"""The oracle scene file: each learned plan placed in the GT scene instead of the predicted one.

`write_oracle_scenes(preds_path, records_dir, out_path)` writes one scene line (docs/predictions_format.md,
the format `vad filter --scenes` reads) per predictions-file line: the learned plan and ego state of that
line, with the sample's GT agents (score 1.0, one mode of probability 1.0 along the GT future; steps
without an annotation hold the last annotated position, or the t0 centre when none is annotated) and its
GT map polylines (score 1.0). Filtering that file gives the "oracle scene + filter" row of `vad eval`,
which separates the filter's own effect from perception errors.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from eval.jsonl import json_lines
from vad.conventions import DETECTION_CLASSES, MAP_CLASS_NAMES, Box
from vad.data.manifest import RecordStore
from vad.data.record import SceneRecord


def _round(a: np.ndarray, nd: int = 4) -> list:
    return np.round(np.asarray(a, dtype=np.float64), nd).tolist()


def hold_last_valid(future: np.ndarray, mask: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(T, 2) [m] positions with unannotated steps holding the last annotated one (`start` (2,) before any)."""
    out = np.array(future, dtype=np.float64, copy=True)
    last = np.asarray(start, dtype=np.float64)
    for t in range(len(out)):
        if mask[t] and np.all(np.isfinite(out[t])):
            last = out[t]
        else:
            out[t] = last
    return out


def oracle_agents(record: SceneRecord) -> list[dict[str, Any]]:
    """The record's GT agents as scene-format agents: score 1.0, one mode of probability 1.0."""
    agents = []
    for i, box in enumerate(np.asarray(record.boxes, dtype=np.float64)):
        traj = hold_last_valid(record.agent_future[i], record.agent_future_mask[i], box[[Box.X, Box.Y]])
        agents.append(
            {
                "box": _round(box[[Box.X, Box.Y, Box.L, Box.W, Box.YAW]]),
                "box3d": _round(box),
                "score": 1.0,
                "label": DETECTION_CLASSES[int(record.labels[i])],
                "modes": [{"prob": 1.0, "traj": _round(traj)}],
            }
        )
    return agents


def oracle_map(record: SceneRecord) -> list[dict[str, Any]]:
    """The record's GT polylines as scene-format map elements with score 1.0."""
    return [
        {"label": MAP_CLASS_NAMES[int(lab)], "score": 1.0, "points": _round(pts)}
        for pts, lab in zip(record.map_points, record.map_labels, strict=False)
    ]


def oracle_line(pred_line: dict[str, Any], record: SceneRecord) -> dict[str, Any]:
    """One scene line: the predictions line's plan, ego, command and dt with the record's GT scene."""
    return {
        "token": record.sample_token,
        "scene_token": record.scene_token,
        "dt": pred_line.get("dt", 0.5),
        "command": int(pred_line.get("command", record.command)),
        "ego": pred_line["ego"],
        "plan": pred_line["plan"],
        "agents": oracle_agents(record),
        "map": oracle_map(record),
        "source": {"oracle": True, "preds": pred_line.get("source", {})},
    }


def _pred_lines(path: Path) -> Iterator[tuple[int, dict[str, Any]]]:
    for n, d in json_lines(path):
        for key in ("token", "plan", "ego"):
            if key not in d:
                raise ValueError(f"{path}:{n}: field '{key}' missing")
        yield n, d


def write_oracle_scenes(
    preds_path: str | os.PathLike, records_dir: str | os.PathLike, out_path: str | os.PathLike
) -> int:
    """Write the oracle scene file for every line of `preds_path`; returns the number of lines written.

    ValueError names the file, the line and the field (a token without a record is one).
    The output is written under a temporary name and renamed when complete.
    """
    from safety.scene_io import write_jsonl

    preds_path = Path(preds_path)
    if not preds_path.is_file():
        raise FileNotFoundError(f"{preds_path}: no such predictions file")
    store = RecordStore(records_dir)

    def lines() -> Iterator[dict[str, Any]]:
        for n, d in _pred_lines(preds_path):
            token = str(d["token"])
            if not store.has(token):
                raise ValueError(f"{preds_path}:{n}: token {token!r} has no record in {records_dir}")
            yield oracle_line(d, store.load(token))

    return write_jsonl(out_path, lines())
