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
