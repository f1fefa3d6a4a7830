"""`vad data synth` output: the devkit loads tables and maps, links walk, the truth matches the tables."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vad.conventions import Command
from vad.synth.config import SynthConfig
from vad.synth.generate import generate_dataset

CFG = SynthConfig(scenes=2, seed=0, image_size=(48, 27), scene_seconds=14.0)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("synth") / "ds"
    summary = generate_dataset(root, CFG)
    assert summary.keyframes == 2 * 28 and summary.images == 6 * summary.keyframes
    assert summary.unsafe_scenes == 0 and summary.annotations > 0
    return root


@pytest.fixture(scope="module")
def nusc(dataset):
    from nuscenes.nuscenes import NuScenes

    return NuScenes(version="v1.0-synth", dataroot=str(dataset), verbose=False)


@pytest.fixture(scope="module")
def truth(dataset) -> dict:
    return json.loads((dataset / "synth" / "truth.json").read_text())


def test_tables_link_up(nusc):
    assert len(nusc.scene) == 2 and len(nusc.map) == 4  # every official location has its map, as in nuScenes
    listed = [t for m in nusc.map for t in m["log_tokens"]]
    assert sorted(listed) == sorted(log["token"] for log in nusc.log)  # each log in exactly one map record
    for scene in nusc.scene:
        tok, seen, prev = scene["first_sample_token"], 0, ""
        while tok:
            s = nusc.get("sample", tok)
            assert s["prev"] == prev and s["scene_token"] == scene["token"]
            assert set(s["data"]) == {"CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_FRONT_LEFT", "CAM_BACK",
                                      "CAM_BACK_LEFT", "CAM_BACK_RIGHT", "LIDAR_TOP"}
            prev, tok, seen = tok, s["next"], seen + 1
        assert seen == scene["nbr_samples"] and prev == scene["last_sample_token"]
        assert nusc.get("log", scene["log_token"])["map_token"] == nusc.map[0]["token"]  # the first location
    for inst in nusc.instance:
        tok, n = inst["first_annotation_token"], 0
        while tok:
            ann = nusc.get("sample_annotation", tok)
            assert ann["instance_token"] == inst["token"]
            last, tok, n = tok, ann["next"], n + 1
        assert n == inst["nbr_annotations"] and last == inst["last_annotation_token"]
    first = nusc.sample[0]
    sd = nusc.get("sample_data", first["data"]["CAM_FRONT"])
    while sd["next"]:  # camera sample_data of one channel chain through the scene, one per keyframe
        nxt = nusc.get("sample_data", sd["next"])
        assert nxt["prev"] == sd["token"] and nxt["timestamp"] - sd["timestamp"] == 500_000
        sd = nxt


def test_sensor_files_exist_and_parse(nusc, dataset):
    from nuscenes.utils.data_classes import LidarPointCloud
    from PIL import Image

    s = nusc.sample[3]
    for ch, tok in s["data"].items():
        path = Path(nusc.get_sample_data_path(tok))
        assert path.is_file()
        if ch.startswith("CAM"):
            assert Image.open(path).size == CFG.image_size
            cs = nusc.get("calibrated_sensor", nusc.get("sample_data", tok)["calibrated_sensor_token"])
            k = np.array(cs["camera_intrinsic"])
            assert k.shape == (3, 3) and 0 < k[0, 2] < CFG.image_size[0] and 0 < k[1, 2] < CFG.image_size[1]
        else:
            pc = LidarPointCloud.from_file(str(path))
            assert pc.points.shape[0] == 4 and pc.points.shape[1] > 100
    splits = json.loads((dataset / "v1.0-synth" / "splits.json").read_text())
    assert sorted(splits["train"] + splits["val"]) == sorted(sc["name"] for sc in nusc.scene)
    assert splits["train"] and splits["val"]


def test_truth_matches_the_tables(nusc, truth):
    """What a converter computes with the devkit equals the generator's truth (boxes, velocities, futures)."""
    from pyquaternion import Quaternion

    n_agents = 0
    for s in nusc.sample:
        t = truth["samples"][s["token"]]
        ep = nusc.get("ego_pose", nusc.get("sample_data", s["data"]["LIDAR_TOP"])["ego_pose_token"])
        q, tr = Quaternion(ep["rotation"]), np.array(ep["translation"])
        by_tok = {a["annotation_token"]: a for a in t["agents"]}
        for at in s["anns"]:
            b = nusc.get_box(at)
            b.translate(-tr)
            b.rotate(q.inverse)
            inside = -30 <= b.center[0] <= 30 and -15 <= b.center[1] <= 15
            assert inside == (at in by_tok)
            if not inside:
                continue
            a = by_tok[at]
            n_agents += 1
            v = q.inverse.rotation_matrix[:2, :2] @ nusc.box_velocity(at)[:2]
            yaw_err = (a["box"][6] - b.orientation.yaw_pitch_roll[0] + np.pi) % (2 * np.pi) - np.pi
            assert np.allclose(a["box"][:3], b.center, atol=1e-6)
            assert np.allclose(a["box"][3:6], [b.wlh[1], b.wlh[0], b.wlh[2]], atol=1e-9)
            assert abs(yaw_err) < 1e-6 and np.allclose(a["box"][7:], v, atol=1e-6)
            assert a["category"] == nusc.get("sample_annotation", at)["category_name"]
        fut, nxt = [], s["next"]
        while nxt and len(fut) < 6:
            s2 = nusc.get("sample", nxt)
            ep2 = nusc.get("ego_pose", nusc.get("sample_data", s2["data"]["LIDAR_TOP"])["ego_pose_token"])
            fut.append(q.inverse.rotate(np.array(ep2["translation"]) - tr)[:2])
            nxt = s2["next"]
        assert t["ego_future_mask"] == [i < len(fut) for i in range(6)]
        if fut:
            assert np.allclose(np.array(t["ego_future"])[: len(fut)], fut, atol=1e-6)
    assert n_agents > 20


def test_commands_and_hazards(nusc, truth):
    scenes = {sc["name"]: sc for sc in truth["scenes"].values()}
    left = scenes["synth-0000"]  # scene 0 turns left (the cycle in vad.synth.scenario.scene_spec)
    assert left["route"] == "left"
    cmds = [truth["samples"][tok]["command"] for tok in left["sample_tokens"]]
    assert Command.TURN_LEFT in cmds and Command.TURN_RIGHT not in cmds
    for sc in scenes.values():
        assert sc["checks"]["ego_collisions"] == 0 and sc["checks"]["ego_off_road"] == 0
        desc = next(s["description"] for s in nusc.scene if s["name"] == sc["name"])
        for hz in sc["hazards"]:
            assert hz["type"] in desc
    assert [h["type"] for h in scenes["synth-0000"]["hazards"]] == ["cut_in"]
    assert [h["type"] for h in scenes["synth-0001"]["hazards"]] == ["lead_brake"]


def test_maps_load_in_the_devkit(nusc, dataset):
    from nuscenes.map_expansion.map_api import NuScenesMap

    loc = nusc.get("log", nusc.scene[0]["log_token"])["location"]
    m = NuScenesMap(dataroot=str(dataset), map_name=loc)
    s = nusc.sample[10]
    ep = nusc.get("ego_pose", nusc.get("sample_data", s["data"]["LIDAR_TOP"])["ego_pose_token"])
    x, y = ep["translation"][:2]
    recs = m.get_records_in_patch((x - 30, y - 15, x + 30, y + 15), mode="intersect")
    for layer in ("drivable_area", "road_segment", "lane", "road_divider"):
        assert recs[layer], layer
    lane = m.get("lane", recs["lane"][0])
    assert lane["left_lane_divider_segment_nodes"] and lane["right_lane_divider_segment_nodes"]
    assert m.extract_polygon(lane["polygon_token"]).area > 10.0
    assert m.get_closest_lane(x, y, radius=3.0)  # the ego drives on a lane
    assert m.layers_on_point(x, y)["drivable_area"]
    mask = nusc.get("map", nusc.get("log", nusc.scene[0]["log_token"])["map_token"])["mask"]
    xs = [nusc.get("ego_pose", sd["ego_pose_token"])["translation"] for sd in nusc.sample_data]
    assert mask.is_on_mask(np.array([p[0] for p in xs]), np.array([p[1] for p in xs])).all()
    crossings = [m.get("ped_crossing", t) for t in [r["token"] for r in m.ped_crossing]]
    assert crossings and all(m.extract_polygon(c["polygon_token"]).area > 5 for c in crossings)


def test_map_lines_found_in_every_patch_they_cross(nusc, dataset):
    """`get_records_in_patch` (nodes in the patch) finds every divider that runs through a patch for 5 m or more."""
    from nuscenes.map_expansion.map_api import NuScenesMap
    from shapely.geometry import box

    m = NuScenesMap(dataroot=str(dataset), map_name=nusc.get("log", nusc.scene[0]["log_token"])["location"])
    layers = ("lane_divider", "road_divider")
    lines = {layer: [(r["token"], m.extract_line(r["line_token"])) for r in getattr(m, layer)] for layer in layers}
    crossing = 0
    for s in nusc.sample[::4]:
        ep = nusc.get("ego_pose", nusc.get("sample_data", s["data"]["LIDAR_TOP"])["ego_pose_token"])
        x, y = ep["translation"][:2]
        patch = (x - 30, y - 15, x + 30, y + 15)
        found = m.get_records_in_patch(patch, list(layers), mode="intersect")
        for layer in layers:
            through = {t for t, line in lines[layer] if line.intersection(box(*patch)).length >= 5.0}
            assert through <= set(found[layer]), layer
            crossing += len(through)
    assert crossing > 20


def test_prediction_rasterizer_opens_every_map(nusc, dataset):
    """The devkit's prediction input (static layers + agent history) loads the map of every official location."""
    from nuscenes.prediction import PredictHelper
    from nuscenes.prediction.input_representation.agents import AgentBoxesWithFadedHistory
    from nuscenes.prediction.input_representation.combinators import Rasterizer
    from nuscenes.prediction.input_representation.interface import InputRepresentation
    from nuscenes.prediction.input_representation.static_layers import StaticLayerRasterizer

    helper = PredictHelper(nusc)
    rep = InputRepresentation(StaticLayerRasterizer(helper), AgentBoxesWithFadedHistory(helper, seconds_of_history=1),
                              Rasterizer())
    s = nusc.sample[10]
    inst = nusc.get("sample_annotation", s["anns"][0])["instance_token"]
    img = rep.make_input_representation(inst, s["token"])
    assert img.shape == (500, 500, 3) and img.any()


def _digest(root: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def test_deterministic_for_a_seed(tmp_path):
    cfg = replace(CFG, scenes=2, scene_seconds=1.0, image_size=(32, 18))
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    generate_dataset(a, cfg)
    generate_dataset(b, replace(cfg, workers=2))  # parallel scenes write the same bytes
    generate_dataset(c, replace(cfg, seed=1))
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)
    with pytest.raises(FileExistsError, match="--overwrite"):
        generate_dataset(a, cfg)
    assert not list(tmp_path.glob(".*partial*"))
