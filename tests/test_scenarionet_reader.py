"""The ScenarioNet reader on the real nuScenes v1.0-mini scenario files, and its restricted unpickler."""

from __future__ import annotations

import collections
import math
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from vad.conventions import DETECTION_CLASSES, MAP_POINTS, T_FUTURE, X_RANGE, Y_RANGE, Box, MapClass
from vad.data.scenarionet import (
    ScenarioFormatError,
    keyframes,
    load_scenario,
    safe_load_pickle,
    scenario_files,
)

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SCENES = DATA / "nuscenes-mini-scenarionet"
FRAME = DATA / "nuscenes-frame-scene0061" / "n015-2018-07-24-11-22-45+0800.pkl"
needs_data = pytest.mark.skipif(not SCENES.is_dir(), reason=f"real nuScenes data not found at {SCENES}")
SCENE_0061 = SCENES / "sd_nuscenes_v1.0-mini_scene-0061.pkl"


@pytest.fixture(scope="module")
def scene0061():
    return load_scenario(SCENE_0061)


@pytest.mark.real_data
@needs_data
def test_keyframe_counts_match_the_files():
    total = 0
    for path in scenario_files(SCENES):
        raw = safe_load_pickle(path)
        scenario = load_scenario(path)
        kfs = list(keyframes(scenario))
        assert len(kfs) == len(range(0, raw["length"], 5)) == math.ceil(raw["length"] / 5)
        assert [k.frame_index for k in kfs] == list(range(0, raw["length"], 5))
        assert len({k.sample_token for k in kfs}) == len(kfs)
        total += len(kfs)
    assert total == 404  # nuScenes v1.0-mini has 404 samples in its 10 scenes


@pytest.mark.real_data
@needs_data
def test_agent_counts_match_the_files(scene0061):
    raw = safe_load_pickle(SCENE_0061)
    from nuscenes.eval.detection.utils import category_to_detection_name

    for kf in keyframes(scene0061, x_range=None, y_range=None):
        f = kf.frame_index
        expected = [
            tid
            for tid, tr in raw["tracks"].items()
            if tid != "ego"
            and tr["state"]["valid"][f] > 0
            and category_to_detection_name(tr["metadata"]["type"])
        ]
        assert sorted(kf.instance_tokens) == sorted(
            raw["tracks"][t]["metadata"]["original_id"] for t in expected
        )
        assert kf.boxes.shape == (len(expected), 9) and kf.agent_future.shape == (len(expected), T_FUTURE, 2)


@pytest.mark.real_data
@needs_data
@pytest.mark.skipif(not FRAME.is_file(), reason=f"the scene-0061 keyframe info not found at {FRAME}")
def test_first_keyframe_matches_the_official_annotation(scene0061):
    """Class histogram and ego pose against the mmdetection3d info of the same nuScenes sample."""
    info = safe_load_pickle(FRAME)  # also shows the unpickler admits protocol-2 numpy pickles
    sample = info["data_list"][0]
    names = {v: k for k, v in info["metainfo"]["categories"].items()}
    official = collections.Counter(
        names[i["bbox_label_3d"]] for i in sample["instances"] if i["bbox_label_3d"] >= 0
    )
    kf = next(keyframes(scene0061, x_range=None, y_range=None))
    assert collections.Counter(DETECTION_CLASSES[c] for c in kf.labels) == official
    # every box, taken to the global frame, is the official annotation (LiDAR-frame boxes of the same sample)
    lidar_to_global = np.asarray(sample["ego2global"]) @ np.asarray(sample["lidar_points"]["lidar2ego"])
    lidar_yaw = math.atan2(lidar_to_global[1, 0], lidar_to_global[0, 0])
    ego_yaw = math.atan2(kf.ego_to_global[1, 0], kf.ego_to_global[0, 0])
    centres = (kf.ego_to_global @ np.column_stack([kf.boxes[:, :3], np.ones(len(kf.boxes))]).T).T[:, :2]
    for inst in (i for i in sample["instances"] if i["bbox_label_3d"] >= 0):
        b = np.asarray(inst["bbox_3d"])  # x, y, z, l, w, h, yaw in the LiDAR frame
        j = int(np.argmin(np.linalg.norm(centres - (lidar_to_global @ np.append(b[:3], 1.0))[:2], axis=1)))
        np.testing.assert_allclose(centres[j], (lidar_to_global @ np.append(b[:3], 1.0))[:2], atol=1e-3)
        np.testing.assert_allclose(kf.boxes[j, 3:6], b[3:6], atol=1e-3)
        yaw_err = (kf.boxes[j, 6] + ego_yaw - (b[6] + lidar_yaw) + np.pi) % (2 * np.pi) - np.pi
        assert abs(yaw_err) < 1e-3
    # the ego position is the rear axle (nuScenes ego_pose): within 0.3 m, not 1.3 m ahead as a box centre
    ego2global = np.asarray(sample["ego2global"])
    offset = np.linalg.inv(ego2global) @ np.append(kf.ego_to_global[:3, 3], 1.0)
    assert abs(offset[1]) < 0.05 and abs(offset[0]) < 0.3


@pytest.mark.real_data
@needs_data
def test_keyframe_geometry_is_in_the_t0_ego_frame(scene0061):
    kfs = list(keyframes(scene0061))
    for kf in kfs:
        assert np.all(kf.boxes[:, Box.X] >= X_RANGE[0]) and np.all(kf.boxes[:, Box.X] <= X_RANGE[1])
        assert np.all(np.abs(kf.boxes[:, Box.Y]) <= Y_RANGE[1])
        assert kf.map_points.shape[1:] == (MAP_POINTS, 2)
        assert np.all(np.abs(kf.map_points[..., 0]) <= X_RANGE[1] + 1e-6)
        assert np.all(np.abs(kf.map_points[..., 1]) <= Y_RANGE[1] + 1e-6)
        assert set(kf.map_labels.tolist()) <= {MapClass.DIVIDER, MapClass.BOUNDARY}
        assert np.all(np.abs(kf.boxes[:, Box.YAW]) <= np.pi)
    first, second = kfs[0], kfs[1]
    assert first.ego_future[-1, 0] > 20.0  # the ego drives forward (+x) at ~9 m/s
    assert not first.ego_history_mask.any() and first.ego_future_mask.all()
    assert not kfs[-1].ego_future_mask.any()
    # the next keyframe's origin is the first future point
    np.testing.assert_allclose(
        np.linalg.inv(first.ego_to_global)[:2] @ second.ego_to_global[:, 3],
        np.append(first.ego_future[0], 0.0)[:2],
        atol=1e-9,
    )
    # box sizes: length along the heading (cars are longer than wide)
    cars = first.boxes[first.labels == DETECTION_CLASSES.index("car")]
    assert np.all(cars[:, Box.L] > cars[:, Box.W])
    assert scene0061.ego.length[0] > scene0061.ego.width[0]  # the files' swapped ego size is undone


class _Evil:
    def __reduce__(self):
        return (os.system, ("touch should_not_exist",))


def test_disallowed_global_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"metadata": {}, "tracks": _Evil()}))
    with pytest.raises(ScenarioFormatError) as e:
        load_scenario(path)
    assert str(path) in str(e.value) and "system" in str(e.value)
    assert not (tmp_path / "should_not_exist").exists()


def test_missing_field_and_garbage_are_clear_errors(tmp_path):
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(pickle.dumps({"metadata": {"sdc_id": "ego"}, "length": 3}))
    with pytest.raises(ScenarioFormatError, match="field 'tracks' missing"):
        load_scenario(bad)
    junk = tmp_path / "junk.pkl"
    junk.write_bytes(b"not a pickle")
    with pytest.raises(ScenarioFormatError, match="junk.pkl"):
        load_scenario(junk)


class _Call:
    """Pickles as the call `func(*args)`: what a crafted file can ask of an allowed global."""

    def __init__(self, func, args):
        self.func, self.args = func, args

    def __reduce__(self):
        return (self.func, self.args)


_GIB = 2**30
_BUILD_OBJECT_ARRAY = (  # an empty array given object items and too few of them: numpy leaves dangling pointers
    b"\x80\x02cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85C\x01b\x87R"
    b"(K\x01K\x03\x85cnumpy\ndtype\nX\x02\x00\x00\x00O8\x89\x88\x87R\x89]K\x01atb."
)
_BUILD_OBJECT_FLAGS = (  # a plain 8-byte void dtype whose state claims object items
    b"\x80\x02cnumpy\ndtype\nX\x02\x00\x00\x00V8\x89\x88\x87R(K\x03X\x01\x00\x00\x00|NNNK\x08K\x01K?tb."
)


@pytest.mark.parametrize(
    "data, message",
    [
        (b"cbuiltins\nbytearray\n(J" + _GIB.to_bytes(4, "little") + b"tR.", "bytearray"),  # 29 bytes -> 1 GiB
        (pickle.dumps(_Call(np.core.multiarray._reconstruct, (np.ndarray, (_GIB,), b"b")), protocol=2), "_reconstruct"),
        (pickle.dumps(_Call(np.ndarray, ((_GIB,),)), protocol=2), "numpy.ndarray called"),
        (b"\x80\x02cnumpy\nndarray\nJ" + _GIB.to_bytes(4, "little") + b"\x85\x85\x81.", "ndarray.__new__"),
        (pickle.dumps(_Call(np.core.multiarray.scalar, (np.dtype(f"U{_GIB // 4}"),)), protocol=2), "scalar"),
        (pickle.dumps({"a": np.array([1, "x"], dtype=object)}, protocol=4), "dtype object"),
        (_BUILD_OBJECT_ARRAY, "dtype object"),
        (_BUILD_OBJECT_FLAGS, "its items are Python objects"),
    ],
    ids=["bytearray-size", "reconstruct-size", "ndarray-call", "ndarray-new", "scalar-size", "object-array",
         "object-state", "object-flags"],
)
def test_calls_numpy_never_makes_are_refused(tmp_path, data, message):
    """A few bytes must not allocate an array of a size they merely name, nor build object items."""
    path = tmp_path / "crafted.pkl"
    path.write_bytes(data)
    with pytest.raises(ScenarioFormatError) as e:
        safe_load_pickle(path)
    assert str(path) in str(e.value) and message in str(e.value)


def test_numpy_and_builtin_values_still_load(tmp_path):
    value = {"f": np.arange(6.0).reshape(2, 3)[:, ::2], "fortran": np.asfortranarray(np.ones((2, 3), np.float32)),
             "b": np.array([True, False]), "i": np.int64(3), "x": np.float64(2.5), "s": "str", "set": {1, 2},
             "fs": frozenset({3}), "ba": bytearray(b"ab"), "t": (1, None), "l": [1.5], "u": np.array(["ab"])}
    # protocol 2 names builtins by their Python 2 module '__builtin__'; protocol 5 (Python 3.14's default)
    # rebuilds arrays through numpy's _frombuffer
    for protocol in (2, 4, 5):
        path = tmp_path / f"ok{protocol}.pkl"
        path.write_bytes(pickle.dumps(value, protocol=protocol))
        back = safe_load_pickle(path)
        for k, v in back.items():
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(v, value[k], err_msg=k)
            else:
                assert v == value[k], k


def test_a_protocol_5_frombuffer_call_other_than_numpys_is_refused(tmp_path):
    import pickletools

    from numpy.core.numeric import _frombuffer

    good = pickle.dumps({"a": np.arange(4.0)}, protocol=5)
    assert b"_frombuffer" in good and any(op.name == "BYTEARRAY8" for op, _, _ in pickletools.genops(good))

    class Call:  # _frombuffer called otherwise than numpy's own pickles call it: a shape that is no int tuple
        def __reduce__(self):
            return _frombuffer, (bytearray(32), np.dtype("f8"), [4], "C")

    assert np.array_equal(pickle.loads(pickle.dumps(Call(), protocol=5)), np.zeros(4))  # numpy itself takes it
    # the same call with an object dtype: numpy would fill pointers from the file's bytes
    bad = pickle.dumps({"a": np.arange(4.0)}, protocol=5).replace(b"\x8c\x02f8", b"\x8c\x02O8")
    for name, data in (("call", pickle.dumps({"a": Call()}, protocol=5)), ("object", bad)):
        path = tmp_path / f"{name}.pkl"
        path.write_bytes(data)
        with pytest.raises(ScenarioFormatError, match="refused to unpickle"):
            safe_load_pickle(path)
