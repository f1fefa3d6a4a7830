"""One scene record per keyframe: the `SceneRecord` dataclass and its safe on-disk form (one `.npz`).

A record holds everything the Dataset needs for one nuScenes-style keyframe, already in the t0 ego frame
(x forward, y left, z up, rear-axle origin; vad.conventions). Arrays are stored in a single `.npz` written
with `allow_pickle=False`; strings and scalars travel as one JSON document inside the same file (key
`meta`, a 0-d unicode array), so a record is one file, written under a temporary name and renamed.
The layout is described in docs/records_format.md; `FORMAT_VERSION` changes whenever it does.

Records without images are valid (empty camera list): ScenarioNet scenes are converted that way.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vad.conventions import BOX_DIM, EGO_STATUS_DIM, MAP_POINTS, T_FUTURE, T_HISTORY

FORMAT_VERSION = 1
RECORD_SUFFIX = ".npz"


class RecordFormatError(ValueError):
    """A record or manifest file is missing, malformed, or of another format version (names the file)."""


@dataclass
class SceneRecord:
    """One keyframe. Shapes: N cameras, A agents, M map polylines; all geometry in the t0 ego frame."""

    sample_token: str
    scene_token: str
    scene_name: str
    prev_token: str  # "" at the scene start
    next_token: str  # "" at the scene end
    timestamp: int  # [us] nuScenes keyframe timestamp
    camera_names: list[str]  # (N,) e.g. CAM_FRONT, ...; may be empty
    image_paths: list[str]  # (N,) relative to the manifest's dataroot (or absolute)
    image_sizes: np.ndarray  # (N, 2) int64 [px] (W, H) of the stored images
    intrinsics: np.ndarray  # (N, 3, 3) [px] of the stored images
    cam_to_ego: np.ndarray  # (N, 4, 4) camera frame -> t0 ego frame (nuScenes camera: x right, y down, z fwd)
    ego_to_global: np.ndarray  # (4, 4) t0 ego frame -> global (map) frame [m]
    ego_status: np.ndarray  # (5,) vad.conventions.EgoStatus [m/s, m/s^2, rad/s]
    command: int  # vad.conventions.Command
    ego_history: np.ndarray  # (T_h, 2) [m] rear-axle positions at t = -T_h..-1 (oldest first)
    ego_history_mask: np.ndarray  # (T_h,) bool
    ego_future: np.ndarray  # (T_f, 2) [m] rear-axle positions at t = 1..T_f
    ego_future_mask: np.ndarray  # (T_f,) bool
    boxes: np.ndarray  # (A, 9) vad.conventions.Box: centre, size, yaw [rad], velocity [m/s] in the ego frame
    labels: np.ndarray  # (A,) int64 index into DETECTION_CLASSES
    instance_tokens: list[str]  # (A,)
    agent_future: np.ndarray  # (A, T_f, 2) [m] box-centre positions at t = 1..T_f
    agent_future_mask: np.ndarray  # (A, T_f) bool
    map_points: np.ndarray  # (M, P, 2) [m] P = MAP_POINTS, resampled evenly along the polyline
    map_labels: np.ndarray  # (M,) int64 vad.conventions.MapClass
    extra: dict[str, Any] = field(default_factory=dict)  # JSON-able metadata, e.g. {"hazards": [...]}

    def validate(self, source: str = "<record>") -> SceneRecord:
        """Check dtypes and shapes; raise RecordFormatError naming `source` and the field."""
        n = len(self.camera_names)
        a = len(self.instance_tokens)  # the token list fixes the agent count A
        m = int(np.size(self.map_labels))  # the label vector fixes the polyline count M
        if len(self.image_paths) != n:
            raise RecordFormatError(f"{source}: field 'image_paths' has {len(self.image_paths)} entries, expected {n}")
        for name, (shape, kind) in _array_spec(n, a, m).items():
            setattr(self, name, _check_array(source, name, getattr(self, name), shape, kind))
        for name in _STR_FIELDS:
            if not isinstance(getattr(self, name), str):
                raise RecordFormatError(f"{source}: field '{name}' must be a string")
        problem = token_problem(self.sample_token)
        if problem:  # the token names the record's file: it must not lead out of the records folder
            raise RecordFormatError(f"{source}: field 'sample_token' {problem}")
        if not isinstance(self.extra, dict):
            raise RecordFormatError(f"{source}: field 'extra' must be a JSON object")
        return self


_STR_FIELDS = ("sample_token", "scene_token", "scene_name", "prev_token", "next_token")
_LIST_FIELDS = ("camera_names", "image_paths", "instance_tokens")
_INT_FIELDS = ("timestamp", "command")


def _array_spec(n: int, a: int, m: int) -> dict[str, tuple[tuple[int | None, ...], str]]:
    """Field -> (shape with None = any, dtype kind 'f' float64 / 'i' int64 / 'b' bool)."""
    n_ = None if n < 0 else n  # None: size not checked (used to list the fields)
    a_ = None if a < 0 else a
    m_ = None if m < 0 else m
    return {
        "image_sizes": ((n_, 2), "i"),
        "intrinsics": ((n_, 3, 3), "f"),
        "cam_to_ego": ((n_, 4, 4), "f"),
        "ego_to_global": ((4, 4), "f"),
        "ego_status": ((EGO_STATUS_DIM,), "f"),
        "ego_history": ((T_HISTORY, 2), "f"),
        "ego_history_mask": ((T_HISTORY,), "b"),
        "ego_future": ((T_FUTURE, 2), "f"),
        "ego_future_mask": ((T_FUTURE,), "b"),
        "boxes": ((a_, BOX_DIM), "f"),
        "labels": ((a_,), "i"),
        "agent_future": ((a_, T_FUTURE, 2), "f"),
        "agent_future_mask": ((a_, T_FUTURE), "b"),
        "map_points": ((m_, MAP_POINTS, 2), "f"),
        "map_labels": ((m_,), "i"),
    }


_DTYPES = {"f": np.float64, "i": np.int64, "b": np.bool_}


def _check_array(source: str, name: str, value: Any, shape: tuple[int | None, ...], kind: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.size == 0 and arr.ndim == 1 and shape[0] in (0, None):
        arr = arr.reshape((0,) + tuple(s or 0 for s in shape[1:])).astype(_DTYPES[kind])  # [] -> (0, ...)
    if arr.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, arr.shape, strict=False)):
        want = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise RecordFormatError(f"{source}: field '{name}' has shape {arr.shape}, expected {want}")
    if kind == "b":
        if arr.dtype != np.bool_:
            raise RecordFormatError(f"{source}: field '{name}' has dtype {arr.dtype}, expected bool")
    elif kind == "i":
        if arr.dtype.kind not in "iu":
            raise RecordFormatError(f"{source}: field '{name}' has dtype {arr.dtype}, expected an integer")
    elif arr.dtype.kind not in "fiu":
        raise RecordFormatError(f"{source}: field '{name}' has dtype {arr.dtype}, expected float")
    arr = arr.astype(_DTYPES[kind], copy=False)
    if kind == "f" and not np.all(np.isfinite(arr)):
        raise RecordFormatError(f"{source}: field '{name}' holds non-finite values")
    return arr


def token_problem(sample_token: str) -> str | None:
    """Why `sample_token` cannot name a record file inside a records folder (a path separator, a NUL, or
    empty / "." / ".."), or None."""
    if sample_token in ("", ".", "..") or any(c in sample_token for c in "/\\\0"):
        return f"{sample_token!r} is not a plain file name (it names the record's file)"
    return None


def record_path(records_dir: str | os.PathLike, sample_token: str) -> Path:
    """Where the record of `sample_token` lives inside a records folder (never outside it)."""
    problem = token_problem(sample_token)
    if problem:
        raise RecordFormatError(f"{records_dir}: sample token {problem}")
    return Path(records_dir) / "records" / f"{sample_token}{RECORD_SUFFIX}"


def save_record(path: str | os.PathLike, record: SceneRecord) -> Path:
    """Validate and write `record` to `path` atomically (temporary name, then rename)."""
    path = Path(path)
    record.validate(str(path))
    meta = {"format_version": FORMAT_VERSION, "extra": record.extra}
    meta.update({k: getattr(record, k) for k in _STR_FIELDS})
    meta.update({k: list(getattr(record, k)) for k in _LIST_FIELDS})
    meta.update({k: int(getattr(record, k)) for k in _INT_FIELDS})
    arrays = {name: getattr(record, name) for name in _array_spec(-1, -1, -1)}
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta)), **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)
    return path


def load_record(path: str | os.PathLike) -> SceneRecord:
    """Read and validate one record; RecordFormatError names the file and the field on any problem."""
    path = Path(path)
    if not path.is_file():
        raise RecordFormatError(f"{path}: record file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, MemoryError) as e:  # MemoryError: a header's shape
        raise RecordFormatError(f"{path}: not a readable record ({type(e).__name__}: {e})") from e
    if "meta" not in data:
        raise RecordFormatError(f"{path}: field 'meta' missing")
    try:
        meta = json.loads(str(data.pop("meta")))
    except json.JSONDecodeError as e:
        raise RecordFormatError(f"{path}: field 'meta' is not valid JSON ({e})") from e
    if not isinstance(meta, dict):
        raise RecordFormatError(f"{path}: field 'meta' must be a JSON object")
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise RecordFormatError(
            f"{path}: record format version {version!r}, this code reads version {FORMAT_VERSION}; "
            "convert the dataset again"
        )
    kwargs: dict[str, Any] = {}
    for name in _STR_FIELDS + _LIST_FIELDS + _INT_FIELDS + ("extra",):
        if name not in meta:
            raise RecordFormatError(f"{path}: field '{name}' missing")
        kwargs[name] = meta[name]
    for name in _LIST_FIELDS:
        if not isinstance(kwargs[name], list) or not all(isinstance(s, str) for s in kwargs[name]):
            raise RecordFormatError(f"{path}: field '{name}' must be a list of strings")
    for name in _INT_FIELDS:
        if not isinstance(kwargs[name], int) or isinstance(kwargs[name], bool):
            raise RecordFormatError(f"{path}: field '{name}' must be an integer")
    for name in _array_spec(-1, -1, -1):
        if name not in data:
            raise RecordFormatError(f"{path}: field '{name}' missing")
        kwargs[name] = data[name]
    return SceneRecord(**kwargs).validate(str(path))
