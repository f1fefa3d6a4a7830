"""Read ScenarioNet scenario files (real nuScenes scenes as pickles) safely, and cut them into 2 Hz keyframes.

ScenarioNet's "scenario description" is a pickled dict holding numpy arrays. Unpickling runs code named by
the file, so `load_scenario` uses `SafeUnpickler`, which admits only plain builtin containers and numpy's
array-reconstruction globals, called only as numpy's own pickles call them (so memory stays proportional to
the file, and no array holds Python objects), and refuses everything else with an error naming the file.

Facts about the nuScenes files (checked on the ten v1.0-mini scenes in ../shared/data):
- frames are at 10 Hz; every 5th frame (0, 5, 10, ...) is an original 2 Hz nuScenes keyframe annotation, the
  frames between are linear interpolations;
- positions are global (map) metres; the ego track (`metadata.sdc_id`, "ego") is the nuScenes `ego_pose`, i.e.
  the rear-axle centre, not the box centre: at the first keyframe of scene-0061 it lies 0.157 m behind the
  LIDAR_TOP ego_pose of that sample purely along the heading (0.000 m lateral), a ~17 ms timing offset at
  9.2 m/s, far from the 1.3 m a box-centre position would be ahead of the axle;
- the ego's length and width are swapped (length 1.73, width 4.08): `load_scenario` swaps them back for the
  ego track (the keyframes use vad.conventions' ego footprint anyway);
- map features: `ROAD_LINE_BROKEN_SINGLE_WHITE` (lane dividers) and `ROAD_LINE_SOLID_SINGLE_YELLOW` (road
  dividers) become MapClass.DIVIDER; `ROAD_LINE_SOLID_SINGLE_WHITE` with ids `boundary_*` (closed outlines of
  the drivable area) become MapClass.BOUNDARY; there are no pedestrian crossings.

`keyframes(scenario)` yields one `Keyframe` per 2 Hz keyframe, everything in that keyframe's t0 ego frame
(x forward, y left, rear-axle origin; vad.conventions).
"""

from __future__ import annotations

import _compat_pickle
import io
import math
import os
import pickle
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vad.conventions import (
    BOX_DIM,
    DETECTION_CLASSES,
    DT,
    EGO_STATUS_DIM,
    MAP_POINTS,
    T_FUTURE,
    T_HISTORY,
    X_RANGE,
    Y_RANGE,
    Box,
    EgoStatus,
    MapClass,
    command_from_future,
)
from vad.data.map_polylines import MIN_PIECE_LENGTH, resample
from vad.data.record import SceneRecord

KEYFRAME_STRIDE = 5  # 10 Hz frames per 2 Hz keyframe

# ScenarioNet map feature types -> the project's map classes (boundaries also need the `boundary_` id prefix)
DIVIDER_TYPES = ("ROAD_LINE_BROKEN_SINGLE_WHITE", "ROAD_LINE_SOLID_SINGLE_YELLOW")
BOUNDARY_TYPE = "ROAD_LINE_SOLID_SINGLE_WHITE"
BOUNDARY_ID_PREFIX = "boundary_"

# fallback when a track has no nuScenes category: ScenarioNet object type -> detection class
_TYPE_TO_CLASS = {
    "VEHICLE": "car",
    "PEDESTRIAN": "pedestrian",
    "CYCLIST": "bicycle",
    "TRAFFIC_CONE": "traffic_cone",
    "TRAFFIC_BARRIER": "barrier",
}


class ScenarioFormatError(ValueError):
    """A scenario file is unreadable, refused by the restricted unpickler, or lacks a field (names both)."""


# --- restricted unpickling -----------------------------------------------------------------------------

# numpy array / scalar reconstruction (numpy 1.x and 2.x module names), each checked in how it is called
_RECONSTRUCT = frozenset({("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct")})
_SCALAR = frozenset({("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar")})
# protocol-5 pickles (Python 3.14's default) rebuild an array from its in-band buffer
_FROMBUFFER = frozenset({("numpy.core.numeric", "_frombuffer"), ("numpy._core.numeric", "_frombuffer")})
_CHECKED_CALLS = _RECONSTRUCT | _SCALAR | _FROMBUFFER
_ALLOWED_GLOBALS = _CHECKED_CALLS | frozenset(
    {
        ("builtins", "dict"),
        ("builtins", "list"),
        ("builtins", "tuple"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        ("builtins", "bytearray"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        # protocol-2 pickles encode numpy's raw bytes through this pure function
        ("_codecs", "encode"),
    }
)
# dtype flags of items that are Python objects or pointers (numpy's NPY_ITEM_REFCOUNT, NPY_LIST_PICKLE,
# NPY_ITEM_IS_POINTER, NPY_USE_GETITEM, NPY_USE_SETITEM): numpy fills such arrays from a pickle unchecked
# (a short item list leaves dangling pointers: a crash), and no number array has them
_OBJECT_DTYPE_FLAGS = 0x01 | 0x02 | 0x04 | 0x20 | 0x40
_CONTAINERS = (dict, list, tuple, set, frozenset, bytearray)


class SafeUnpickler(pickle._Unpickler):
    """An unpickler that builds only builtin containers and numpy arrays; any other global is refused.

    It is the pure-Python unpickler (as fast here: the arrays are single byte strings), so that every call
    and every state the file asks for is checked as well: numpy's globals are called only the way numpy's
    own pickles call them (an empty array then filled from the file's bytes, a scalar from its bytes), never
    for an array of a size the file merely names, nor with Python-object items; `bytearray` only from bytes.
    Memory stays proportional to the file's size."""

    dispatch = dict(pickle._Unpickler.dispatch)

    def __init__(self, file: io.BufferedIOBase, source: str):
        super().__init__(file)
        self.source = source
        self._numpy = {}  # the allowed numpy functions this file named: function -> its global name

    def find_class(self, module: str, name: str) -> Any:
        if self.proto < 3 and self.fix_imports:  # Python 2 names of the same globals, as pickle maps them
            module, name = _compat_pickle.NAME_MAPPING.get((module, name), (module, name))
            module = _compat_pickle.IMPORT_MAPPING.get(module, module)
        if (module, name) not in _ALLOWED_GLOBALS:
            raise ScenarioFormatError(
                f"{self.source}: refused to unpickle the global '{module}.{name}' "
                "(only builtin containers and numpy arrays are allowed)"
            )
        found = super().find_class(module, name)
        if (module, name) in _CHECKED_CALLS:
            self._numpy[found] = (module, name)
        return found

    def _refuse(self, what: str) -> None:
        raise ScenarioFormatError(f"{self.source}: refused to unpickle {what} (not how numpy or Python pickle it)")

    def _check_call(self, func: Any, args: Any) -> None:
        """Refuse a call of an allowed global that numpy's and Python's own pickles never make."""
        if not isinstance(args, tuple):
            self._refuse(f"a call of {getattr(func, '__name__', type(func).__name__)} without an argument tuple")
        name = self._numpy.get(func, (None, None))
        if func is np.ndarray:
            self._refuse("an array of a size the file only names (numpy.ndarray called)")
        if name in _RECONSTRUCT and not (len(args) == 3 and args[0] is np.ndarray and isinstance(args[1], tuple)
                                         and args[1] == (0,)):
            self._refuse("numpy's _reconstruct of a non-empty or non-ndarray array")
        if name in _SCALAR and not (len(args) == 2 and isinstance(args[1], bytes)):
            self._refuse("a numpy scalar that is not read from the file's bytes")
        if name in _FROMBUFFER and not (
                len(args) == 4 and isinstance(args[0], (bytes, bytearray)) and isinstance(args[1], np.dtype)
                and not args[1].flags & _OBJECT_DTYPE_FLAGS and isinstance(args[2], tuple)
                and all(isinstance(n, int) for n in args[2]) and args[3] in ("C", "F")):
            self._refuse("numpy's _frombuffer of anything but a number array's bytes")
        if func is bytearray and not (args == () or (len(args) == 1 and isinstance(args[0], bytes))
                                      or (len(args) == 2 and all(isinstance(a, str) for a in args))):
            self._refuse("a bytearray that is not made from bytes")

    def _check_made(self, obj: Any) -> Any:
        if isinstance(obj, np.dtype) and obj.flags & _OBJECT_DTYPE_FLAGS:
            self._refuse(f"the numpy dtype {obj} (its items are Python objects)")
        return obj

    def load_reduce(self) -> None:
        self._check_call(self.stack[-2], self.stack[-1])
        super().load_reduce()
        self._check_made(self.stack[-1])

    def _instantiate(self, klass: Any, args: Any) -> None:  # protocol 0-1 INST / OBJ
        self._check_call(klass, tuple(args) if isinstance(args, list) else args)
        super()._instantiate(klass, args)
        self._check_made(self.stack[-1])

    def load_newobj(self) -> None:  # cls.__new__(cls, *args): builtin containers only
        if not any(self.stack[-2] is c for c in _CONTAINERS):
            self._refuse(f"{getattr(self.stack[-2], '__name__', '?')}.__new__")
        super().load_newobj()

    def load_newobj_ex(self) -> None:
        if not any(self.stack[-3] is c for c in _CONTAINERS):
            self._refuse(f"{getattr(self.stack[-3], '__name__', '?')}.__new__")
        super().load_newobj_ex()

    def load_build(self) -> None:
        inst, state = self.stack[-2], self.stack[-1]
        if isinstance(inst, np.ndarray):  # numpy's state: ([version,] shape, dtype, is_fortran, raw bytes)
            ok = isinstance(state, tuple) and len(state) in (4, 5) and isinstance(state[-1], (bytes, bytearray))
            dtype = state[-3] if ok else None
            if not isinstance(dtype, np.dtype) or dtype.flags & _OBJECT_DTYPE_FLAGS:
                self._refuse("a numpy array whose state is not a number array's raw bytes")
        elif not isinstance(inst, np.dtype):
            self._refuse(f"the state of a {type(inst).__name__}")
        super().load_build()
        self._check_made(inst)

    dispatch[pickle.REDUCE[0]] = load_reduce
    dispatch[pickle.NEWOBJ[0]] = load_newobj
    dispatch[pickle.NEWOBJ_EX[0]] = load_newobj_ex
    dispatch[pickle.BUILD[0]] = load_build


def safe_load_pickle(path: str | os.PathLike) -> Any:
    """Unpickle `path` with `SafeUnpickler`; every failure is a ScenarioFormatError naming the file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ScenarioFormatError(f"{path}: cannot read ({e})") from e
    try:
        return SafeUnpickler(io.BytesIO(data), str(path)).load()
    except ScenarioFormatError:
        raise
    except Exception as e:  # a corrupt pickle can raise almost anything
        raise ScenarioFormatError(f"{path}: not a readable pickle ({type(e).__name__}: {e})") from e


# --- the typed scenario ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Track:
    """One object over the whole scenario, at 10 Hz, in global coordinates."""

    track_id: str
    object_type: str  # ScenarioNet type: VEHICLE / PEDESTRIAN / CYCLIST / TRAFFIC_CONE / TRAFFIC_BARRIER
    category: str  # nuScenes category, e.g. "vehicle.car" ("" if the file has none)
    instance_token: str  # nuScenes instance token (metadata.original_id)
    position: np.ndarray  # (T, 3) [m] global; box centre for agents, rear axle for the ego
    heading: np.ndarray  # (T,) [rad] global yaw
    velocity: np.ndarray  # (T, 2) [m/s] global
    valid: np.ndarray  # (T,) bool
    length: np.ndarray  # (T,) [m] along the heading
    width: np.ndarray  # (T,) [m]
    height: np.ndarray  # (T,) [m]


@dataclass(frozen=True)
class MapFeature:
    feature_id: str
    feature_type: str  # ScenarioNet type, e.g. ROAD_LINE_BROKEN_SINGLE_WHITE
    polyline: np.ndarray  # (N, 2) [m] global


@dataclass(frozen=True)
class Scenario:
    source: str  # the file it came from
    scenario_id: str  # e.g. "scene-0061"
    scene_token: str  # the official nuScenes scene token ("" if absent)
    location: str  # nuScenes map location, e.g. "singapore-onenorth"
    dataset_version: str  # e.g. "nuscenesv1.0-mini"
    sample_rate: float  # [s] frame interval (0.1)
    num_frames: int
    timestamps: np.ndarray  # (T,) [s] from the scenario start
    sdc_id: str
    tracks: dict[str, Track]  # includes the ego under `sdc_id`
    map_features: dict[str, MapFeature]  # only the line features this project uses (dividers, boundaries)

    @property
    def ego(self) -> Track:
        return self.tracks[self.sdc_id]

    @property
    def keyframe_indices(self) -> list[int]:
        return list(range(0, self.num_frames, KEYFRAME_STRIDE))


def _field(source: str, d: Any, key: str, where: str = "") -> Any:
    if not isinstance(d, dict) or key not in d:
        raise ScenarioFormatError(f"{source}: field '{where}{key}' missing")
    return d[key]


def _array(source: str, value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ScenarioFormatError(f"{source}: field '{name}' is not numeric ({e})") from e
    if arr.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, arr.shape, strict=False)
    ):
        want = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ScenarioFormatError(f"{source}: field '{name}' has shape {arr.shape}, expected {want}")
    return arr


def _parse_track(source: str, tid: str, raw: Any, num_frames: int, is_ego: bool) -> Track:
    where = f"tracks.{tid}."
    state = _field(source, raw, "state", where)
    meta = raw.get("metadata", {}) if isinstance(raw, dict) else {}
    t = num_frames

    def col(key: str, shape: tuple[int | None, ...]) -> np.ndarray:
        return _array(source, _field(source, state, key, where + "state."), f"{where}state.{key}", shape)

    position = col("position", (t, None))
    if position.shape[1] not in (2, 3):
        raise ScenarioFormatError(f"{source}: field '{where}state.position' must be (T, 2) or (T, 3)")
    if position.shape[1] == 2:
        position = np.concatenate([position, np.zeros((t, 1))], axis=1)
    sizes = [col(k, (t, None)).reshape(t, -1)[:, 0] for k in ("length", "width", "height")]
    length, width, height = sizes
    if is_ego and np.nanmedian(length) < np.nanmedian(width):  # the converter's ego quirk: swapped sizes
        length, width = width, length
    valid = col("valid", (t,)) > 0.5
    return Track(
        track_id=tid,
        object_type=str(_field(source, raw, "type", where)),
        category=str(meta.get("type", "")) if isinstance(meta, dict) else "",
        instance_token=str(meta.get("original_id", tid)) if isinstance(meta, dict) else tid,
        position=position,
        heading=col("heading", (t,)),
        velocity=col("velocity", (t, 2)),
        valid=valid,
        length=length,
        width=width,
        height=height,
    )


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read one ScenarioNet scenario file into a `Scenario`; ScenarioFormatError names the file and field."""
    source = str(path)
    raw = safe_load_pickle(path)
    if not isinstance(raw, dict):
        raise ScenarioFormatError(f"{source}: top level is a {type(raw).__name__}, expected a dict")
    meta = _field(source, raw, "metadata")
    tracks_raw = _field(source, raw, "tracks")
    features_raw = _field(source, raw, "map_features")
    num_frames = int(_field(source, raw, "length"))
    sdc_id = str(_field(source, meta, "sdc_id", "metadata."))
    if not isinstance(tracks_raw, dict) or sdc_id not in tracks_raw:
        raise ScenarioFormatError(f"{source}: field 'tracks.{sdc_id}' (the ego track) missing")
    sample_rate = float(_field(source, meta, "sample_rate", "metadata."))
    if not math.isclose(sample_rate * KEYFRAME_STRIDE, DT, rel_tol=1e-6):
        raise ScenarioFormatError(
            f"{source}: field 'metadata.sample_rate' is {sample_rate} s; this reader needs {DT / KEYFRAME_STRIDE} s "
            f"(every {KEYFRAME_STRIDE}th frame a {1 / DT:g} Hz keyframe)"
        )
    tracks = {
        str(tid): _parse_track(source, str(tid), tr, num_frames, str(tid) == sdc_id)
        for tid, tr in tracks_raw.items()
    }
    features: dict[str, MapFeature] = {}
    if not isinstance(features_raw, dict):
        raise ScenarioFormatError(f"{source}: field 'map_features' must be a dict")
    for fid, feat in features_raw.items():
        ftype = str(_field(source, feat, "type", f"map_features.{fid}."))
        if ftype not in DIVIDER_TYPES and ftype != BOUNDARY_TYPE:
            continue
        line = _array(
            source,
            _field(source, feat, "polyline", f"map_features.{fid}."),
            f"map_features.{fid}.polyline",
            (None, None),
        )
        if line.shape[1] < 2:
            raise ScenarioFormatError(f"{source}: field 'map_features.{fid}.polyline' needs x, y columns")
        features[str(fid)] = MapFeature(str(fid), ftype, line[:, :2])
    ts = np.asarray(meta.get("ts", np.arange(num_frames) * sample_rate), dtype=np.float64)
    return Scenario(
        source=source,
        scenario_id=str(meta.get("scenario_id", meta.get("id", raw.get("id", Path(source).stem)))),
        scene_token=str(meta.get("scenario_token", "")),
        location=str(meta.get("map", "")),
        dataset_version=str(raw.get("version", "")),
        sample_rate=sample_rate,
        num_frames=num_frames,
        timestamps=ts if ts.shape == (num_frames,) else np.arange(num_frames) * sample_rate,
        sdc_id=sdc_id,
        tracks=tracks,
        map_features=features,
    )


def scenario_files(input_path: str | os.PathLike) -> list[Path]:
    """The scenario files named by a file or a folder (its `*.pkl`, sorted)."""
    p = Path(input_path)
    if p.is_file():
        return [p]
    if p.is_dir():
        files = sorted(
            q for q in p.glob("*.pkl") if not q.name.startswith("dataset_")
        )  # skip ScenarioNet indices
        if not files:
            raise FileNotFoundError(f"{p}: no ScenarioNet scenario files (*.pkl) in this folder")
        return files
    raise FileNotFoundError(f"{p}: no such file or folder")


# --- keyframes in the t0 ego frame -----------------------------------------------------------------------


def detection_class(track: Track) -> int | None:
    """Index into DETECTION_CLASSES, by the devkit's category mapping; None for ignored categories."""
    if track.category:
        from nuscenes.eval.detection.utils import category_to_detection_name  # the official mapping

        name = category_to_detection_name(track.category)
    else:
        name = _TYPE_TO_CLASS.get(track.object_type)
    return None if name is None else DETECTION_CLASSES.index(name)


@dataclass(frozen=True)
class Keyframe:
    """One 2 Hz keyframe; all geometry in its t0 ego frame. A agents, M map polylines."""

    sample_token: str  # "<scenario_id>_kf<index>" (the files do not hold nuScenes sample tokens)
    keyframe_index: int  # 0, 1, ... within the scenario
    frame_index: int  # 10 Hz frame index (= 5 * keyframe_index)
    timestamp_us: int  # [us] from the scenario start
    ego_to_global: np.ndarray  # (4, 4) t0 ego frame -> global
    ego_status: np.ndarray  # (5,) vad.conventions.EgoStatus
    command: int  # vad.conventions.Command from the GT future
    ego_history: np.ndarray  # (T_h, 2) [m] rear-axle positions at t = -T_h..-1
    ego_history_mask: np.ndarray  # (T_h,) bool
    ego_future: np.ndarray  # (T_f, 2) [m] rear-axle positions at t = 1..T_f
    ego_future_mask: np.ndarray  # (T_f,) bool
    instance_tokens: list[str]  # (A,)
    boxes: np.ndarray  # (A, 9) vad.conventions.Box in the t0 frame
    labels: np.ndarray  # (A,) int64 DETECTION_CLASSES index
    agent_future: np.ndarray  # (A, T_f, 2) [m] box centres at t = 1..T_f
    agent_future_mask: np.ndarray  # (A, T_f) bool
    map_points: np.ndarray  # (M, MAP_POINTS, 2) [m] resampled evenly along each clipped polyline
    map_labels: np.ndarray  # (M,) int64 vad.conventions.MapClass


def _wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=np.float64), 2 * np.pi)


def _to_local(xy: np.ndarray, origin: np.ndarray, yaw: float) -> np.ndarray:
    """(..., 2) global points -> the frame at `origin` (2,) with heading `yaw`."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, dtype=np.float64) - origin
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def _rotate_in(v: np.ndarray, yaw: float) -> np.ndarray:
    """(..., 2) global vectors expressed in axes rotated by `yaw`."""
    return _to_local(v, np.zeros(2), yaw)


def _ego_status(ego: Track, f: int, window: int = 2 * KEYFRAME_STRIDE) -> np.ndarray:
    """Velocity, acceleration and yaw rate at frame f, in the t0 frame.

    The files' 10 Hz velocities are raw position differences (noise of ~1 m/s between frames), so the
    status comes from a quadratic least-squares fit of the positions, and a linear fit of the unwrapped
    heading, over the `window` frames (1.0 s) up to and including f: causal, never a later frame (clipped
    at the scenario's start).
    """
    idx = np.arange(max(f - window, 0), f + 1)
    idx = idx[ego.valid[idx]]
    yaw = float(ego.heading[f])
    status = np.zeros(EGO_STATUS_DIM)
    if len(idx) < 3:
        status[[EgoStatus.VX, EgoStatus.VY]] = _rotate_in(ego.velocity[f], yaw)
        return status
    dt = (idx - f) * (DT / KEYFRAME_STRIDE)  # [s]
    coef = np.polyfit(dt, ego.position[idx, :2], 2)  # (3, 2): c2, c1, c0 per axis
    status[[EgoStatus.VX, EgoStatus.VY]] = _rotate_in(coef[1], yaw)
    status[[EgoStatus.AX, EgoStatus.AY]] = _rotate_in(2.0 * coef[0], yaw)
    status[EgoStatus.YAW_RATE] = np.polyfit(dt, np.unwrap(ego.heading[idx]), 1)[0]
    return status


def _clip_polylines(local: np.ndarray, box: Any, closed: bool) -> list[Any]:
    """Pieces (shapely LineStrings) of one t0-frame polyline (N, 2) inside the range box."""
    from shapely.geometry import LineString, MultiLineString
    from shapely.ops import linemerge

    if len(local) < 2:
        return []
    clipped = LineString(local).intersection(box)
    if clipped.is_empty:
        return []
    parts = list(getattr(clipped, "geoms", [clipped]))
    lines = [g for g in parts if g.geom_type == "LineString" and g.length > 0]
    if closed and len(lines) > 1:  # a ring cut at its start point comes back as two touching pieces
        merged = linemerge(MultiLineString(lines))
        lines = list(getattr(merged, "geoms", [merged]))
    return [g for g in lines if g.length >= MIN_PIECE_LENGTH]


def _map_layer(scenario: Scenario) -> list[tuple[MapFeature, int, np.ndarray]]:
    """(feature, MapClass, global bounds (4,) [xmin, ymin, xmax, ymax]) of every divider and boundary."""
    layer = []
    for feat in scenario.map_features.values():
        if feat.feature_type == BOUNDARY_TYPE:
            if not feat.feature_id.startswith(BOUNDARY_ID_PREFIX):
                continue
            label = MapClass.BOUNDARY
        else:
            label = MapClass.DIVIDER
        bounds = np.concatenate([feat.polyline.min(axis=0), feat.polyline.max(axis=0)])
        layer.append((feat, int(label), bounds))
    return layer


def _map_in_frame(
    layer: list[tuple[MapFeature, int, np.ndarray]], origin: np.ndarray, yaw: float, x_range, y_range
) -> tuple[np.ndarray, np.ndarray]:
    from shapely.geometry import box as shapely_box

    region = shapely_box(x_range[0], y_range[0], x_range[1], y_range[1])
    reach = math.hypot(max(abs(v) for v in x_range), max(abs(v) for v in y_range))  # [m] box corner radius
    points, labels = [], []
    for feat, label, bounds in layer:
        if np.any(bounds[:2] > origin + reach) or np.any(bounds[2:] < origin - reach):  # cannot reach the box
            continue
        local = _to_local(feat.polyline, origin, yaw)
        closed = label == MapClass.BOUNDARY and np.allclose(local[0], local[-1])
        for line in _clip_polylines(local, region, closed):
            points.append(resample(line, MAP_POINTS))
            labels.append(label)
    if not points:
        return np.zeros((0, MAP_POINTS, 2)), np.zeros((0,), dtype=np.int64)
    return np.stack(points), np.asarray(labels, dtype=np.int64)


def keyframes(
    scenario: Scenario,
    x_range: tuple[float, float] | None = X_RANGE,
    y_range: tuple[float, float] | None = Y_RANGE,
) -> Iterator[Keyframe]:
    """Yield every 2 Hz keyframe of `scenario` in its t0 ego frame.

    Agents: tracks (not the ego) valid at the keyframe, of a detection class, with their box centre inside
    `x_range` x `y_range` [m] (None: no range filter). Map: dividers and boundaries clipped to the same box
    (to the default box when the range is None) and resampled to MAP_POINTS points.
    Futures and histories step by one keyframe (0.5 s); their masks are False past the scenario's ends or
    where a track is not annotated.
    """
    ego = scenario.ego
    map_x = x_range if x_range is not None else X_RANGE
    map_y = y_range if y_range is not None else Y_RANGE
    agents = [(tr, detection_class(tr)) for tid, tr in scenario.tracks.items() if tid != scenario.sdc_id]
    agents = [(tr, c) for tr, c in agents if c is not None]
    layer = _map_layer(scenario)
    t = scenario.num_frames
    for k, f in enumerate(scenario.keyframe_indices):
        origin, yaw = ego.position[f, :2], float(ego.heading[f])
        hist_f = [f - KEYFRAME_STRIDE * i for i in range(T_HISTORY, 0, -1)]
        fut_f = [f + KEYFRAME_STRIDE * i for i in range(1, T_FUTURE + 1)]
        ego_history_mask = np.array([0 <= g < t and ego.valid[g] for g in hist_f], dtype=bool)
        ego_future_mask = np.array([0 <= g < t and ego.valid[g] for g in fut_f], dtype=bool)
        ego_history = np.zeros((T_HISTORY, 2))
        ego_future = np.zeros((T_FUTURE, 2))
        for i, g in enumerate(hist_f):
            if ego_history_mask[i]:
                ego_history[i] = _to_local(ego.position[g, :2], origin, yaw)
        for i, g in enumerate(fut_f):
            if ego_future_mask[i]:
                ego_future[i] = _to_local(ego.position[g, :2], origin, yaw)
        last = np.flatnonzero(ego_future_mask)
        command = int(command_from_future(float(ego_future[last[-1], 1]) if len(last) else 0.0))

        tokens, boxes, labels, fut, fut_mask = [], [], [], [], []
        for tr, cls in agents:
            if not tr.valid[f]:
                continue
            centre = _to_local(tr.position[f, :2], origin, yaw)
            if x_range is not None and not (x_range[0] <= centre[0] <= x_range[1]):
                continue
            if y_range is not None and not (y_range[0] <= centre[1] <= y_range[1]):
                continue
            b = np.zeros(BOX_DIM)
            b[[Box.X, Box.Y]] = centre
            b[Box.Z] = tr.position[f, 2] - ego.position[f, 2]
            b[[Box.L, Box.W, Box.H]] = tr.length[f], tr.width[f], tr.height[f]
            b[Box.YAW] = _wrap(tr.heading[f] - yaw)
            b[[Box.VX, Box.VY]] = _rotate_in(tr.velocity[f], yaw)
            m = np.array([0 <= g < t and tr.valid[g] for g in fut_f], dtype=bool)
            traj = np.zeros((T_FUTURE, 2))
            idx = np.flatnonzero(m)
            if len(idx):
                traj[idx] = _to_local(tr.position[np.asarray(fut_f)[idx], :2], origin, yaw)
            tokens.append(tr.instance_token)
            boxes.append(b)
            labels.append(cls)
            fut.append(traj)
            fut_mask.append(m)
        map_points, map_labels = _map_in_frame(layer, origin, yaw, map_x, map_y)
        to_global = np.eye(4)
        c, s = math.cos(yaw), math.sin(yaw)
        to_global[:2, :2] = [[c, -s], [s, c]]
        to_global[:3, 3] = ego.position[f]
        yield Keyframe(
            sample_token=f"{scenario.scenario_id}_kf{k:02d}",
            keyframe_index=k,
            frame_index=f,
            timestamp_us=int(round(float(scenario.timestamps[f]) * 1e6)),
            ego_to_global=to_global,
            ego_status=_ego_status(ego, f),
            command=command,
            ego_history=ego_history,
            ego_history_mask=ego_history_mask,
            ego_future=ego_future,
            ego_future_mask=ego_future_mask,
            instance_tokens=tokens,
            boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, BOX_DIM),
            labels=np.asarray(labels, dtype=np.int64),
            agent_future=np.asarray(fut, dtype=np.float64).reshape(-1, T_FUTURE, 2),
            agent_future_mask=np.asarray(fut_mask, dtype=bool).reshape(-1, T_FUTURE),
            map_points=map_points,
            map_labels=map_labels,
        )


def to_records(scenario: Scenario) -> list[SceneRecord]:
    """The scenario's keyframes as the project's scene records (no cameras), linked by prev/next tokens."""
    kfs = list(keyframes(scenario))
    records = []
    for i, kf in enumerate(kfs):
        records.append(
            SceneRecord(
                sample_token=kf.sample_token,
                scene_token=scenario.scene_token or scenario.scenario_id,
                scene_name=scenario.scenario_id,
                prev_token=kfs[i - 1].sample_token if i > 0 else "",
                next_token=kfs[i + 1].sample_token if i + 1 < len(kfs) else "",
                timestamp=kf.timestamp_us,
                camera_names=[],
                image_paths=[],
                image_sizes=np.zeros((0, 2), dtype=np.int64),
                intrinsics=np.zeros((0, 3, 3)),
                cam_to_ego=np.zeros((0, 4, 4)),
                ego_to_global=kf.ego_to_global,
                ego_status=kf.ego_status,
                command=kf.command,
                ego_history=kf.ego_history,
                ego_history_mask=kf.ego_history_mask,
                ego_future=kf.ego_future,
                ego_future_mask=kf.ego_future_mask,
                boxes=kf.boxes,
                labels=kf.labels,
                instance_tokens=list(kf.instance_tokens),
                agent_future=kf.agent_future,
                agent_future_mask=kf.agent_future_mask,
                map_points=kf.map_points,
                map_labels=kf.map_labels,
                extra={
                    "source": "scenarionet",
                    "location": scenario.location,
                    "scenario_file": Path(scenario.source).name,
                    "frame_index": kf.frame_index,
                    "timestamp_origin": "scenario start",  # the files hold no absolute nuScenes timestamps
                },
            )
        )
    return records
