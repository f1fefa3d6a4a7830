"""The nuScenes-format converter on a tiny hand-made dataset of known geometry, and its bad-input errors."""

import json
import shutil

import data_tiny_nuscenes as tiny
import numpy as np
import pytest

from vad.conventions import DETECTION_CLASSES, Command, MapClass
from vad.data.convert import convert_dataset
from vad.data.manifest import RecordStore
from vad.data.nuscenes_source import DatasetError


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return tiny.write_tiny_dataset(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="module")
def store(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "records"
    convert_dataset(dataset, tiny.VERSION, out, progress=False)
    return RecordStore(out)


def test_manifest_lists_the_scene_in_time_order(store, dataset):
    m = store.manifest
    assert m.source == "nuscenes" and m.version == tiny.VERSION and m.dataroot == str(dataset.resolve())
    assert m.splits["train"] == [f"s{k:02d}" for k in range(tiny.N_KEYFRAMES)]  # scene-0061 is in mini_train
    assert m.counts == {"train": tiny.N_KEYFRAMES, "val": 0}
    assert store.load("s03").prev_token == "s02" and store.load("s00").prev_token == ""


def test_car_ten_metres_ahead_is_x10_y0(store):
    r = store.load("s00")
    car = r.instance_tokens.index("car1")
    np.testing.assert_allclose(r.boxes[car], [10, 0, 0.8, 4.5, 1.9, 1.6, 0, tiny.SPEED, 0], atol=1e-6)
    assert DETECTION_CLASSES[r.labels[car]] == "car"
    cone = r.instance_tokens.index("cone")
    np.testing.assert_allclose(r.boxes[cone, :3], [8, 2, 0.4], atol=1e-6)
    assert DETECTION_CLASSES[r.labels[cone]] == "traffic_cone"
    assert "ped" not in r.instance_tokens  # 20 m to the left: outside the 30 m x 15 m half-ranges
    assert "dog" not in r.instance_tokens  # not one of the ten detection classes


def test_agent_futures_and_masks(store):
    r = store.load("s00")
    car = r.instance_tokens.index("car1")
    expected = np.stack([10 + tiny.SPEED * 0.5 * np.arange(1, 7), np.zeros(6)], 1)
    np.testing.assert_allclose(r.agent_future[car, :5], expected[:5], atol=1e-6)
    assert r.agent_future_mask[car].tolist() == [True] * 5 + [False]  # annotated on keyframes 0..5 only
    r4 = store.load("s04")
    assert r4.agent_future_mask[r4.instance_tokens.index("car1")].tolist() == [True] + [False] * 5


def test_ego_history_future_status_and_commands(store):
    r0, r4 = store.load("s00"), store.load("s04")
    assert not r0.ego_history_mask.any() and r0.ego_future_mask.all()
    np.testing.assert_allclose(r0.ego_future, np.stack([2.5 * np.arange(1, 7), np.zeros(6)], 1), atol=1e-6)
    assert r0.command == Command.STRAIGHT
    np.testing.assert_allclose(r4.ego_history, [[-10, 0], [-7.5, 0], [-5, 0], [-2.5, 0]], atol=1e-6)
    assert r4.ego_future[-1, 1] > 2.0 and r4.command == Command.TURN_LEFT  # the left turn starts at 3 s
    # causal: the first keyframe has no earlier pose (and this dataset no CAN bus), so no status
    np.testing.assert_allclose(r0.ego_status, 0.0)
    np.testing.assert_allclose(store.load("s02").ego_status, [tiny.SPEED, 0, 0, 0, 0], atol=1e-6)
    x, y, yaw = tiny.ego_local(2.0)
    gx, _ = tiny.to_global(x, y, yaw)
    np.testing.assert_allclose(r4.ego_to_global[:2, 3], gx[:2], atol=1e-9)


def test_map_polylines_in_the_patch(store):
    r = store.load("s00")
    assert r.map_points.shape[1:] == (20, 2)
    div = r.map_points[r.map_labels == MapClass.DIVIDER]
    assert len(div) == 1 and np.allclose(div[0, :, 1], 0, atol=1e-6)
    assert np.allclose(sorted(div[0, [0, -1], 0]), [-30, 30], atol=1e-6)
    bnd = r.map_points[r.map_labels == MapClass.BOUNDARY]
    assert sorted(np.round(bnd[:, :, 1].mean(1), 6)) == [-4, 4]  # both road edges, never the patch edge
    assert np.allclose(np.abs(bnd[:, :, 1]), 4, atol=1e-6)
    xing = r.map_points[r.map_labels == MapClass.PED_CROSSING]
    assert len(xing) == 1 and np.allclose(xing[0, 0], xing[0, -1])  # closed outline
    assert xing[0, :, 0].min() == pytest.approx(20) and xing[0, :, 0].max() == pytest.approx(24)
    step = np.linalg.norm(np.diff(div[0], axis=0), axis=1)
    np.testing.assert_allclose(step, 60 / 19, atol=1e-6)  # evenly resampled


def test_cameras_calibrated_in_the_ego_frame(store):
    r = store.load("s00")
    assert r.camera_names[0] == "CAM_FRONT" and len(r.camera_names) == 6
    np.testing.assert_allclose(r.cam_to_ego[0, :3, 2], [1, 0, 0], atol=1e-9)  # optical axis = ego x
    np.testing.assert_allclose(r.cam_to_ego[0, :3, 3], [2.0, 0, 1.5], atol=1e-9)
    assert (r.image_sizes == [tiny.IMG_W, tiny.IMG_H]).all()
    assert store.image_path(r, 0).is_file()


def test_existing_output_is_refused_and_replaced_only_with_overwrite(dataset, tmp_path):
    from vad.data.records_output import OutputFolderError

    out = tmp_path / "rec"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    with pytest.raises(OutputFolderError, match="already exists"):
        convert_dataset(dataset, tiny.VERSION, out, progress=False)
    with pytest.raises(OutputFolderError, match="neither a records folder"):  # other files: never replaced
        convert_dataset(dataset, tiny.VERSION, out, progress=False, overwrite=True)
    assert (out / "keep.txt").exists()
    (out / "keep.txt").unlink()
    convert_dataset(dataset, tiny.VERSION, out, progress=False, overwrite=True)  # an empty folder
    (out / "records" / "keep.txt").write_text("x")
    convert_dataset(dataset, tiny.VERSION, out, progress=False, overwrite=True)  # a records folder
    assert (out / "manifest.json").is_file() and not (out / "records" / "keep.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["rec"]  # no temporary folder left


def _broken_copy(dataset, tmp_path, damage):
    root = tmp_path / "ds"
    shutil.copytree(dataset, root)
    damage(root)
    return root


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda r: (r / tiny.VERSION / "sample_annotation.json").unlink(), "sample_annotation.json: table 'sample_annotation' missing"),
        (lambda r: (r / "maps" / "expansion" / f"{tiny.LOCATION}.json").unlink(), f"{tiny.LOCATION}.json: map expansion"),
        (lambda r: (r / "maps" / "expansion" / f"{tiny.LOCATION}.json").write_text("{}"), f"{tiny.LOCATION}.json: the devkit could not load the map"),
        (lambda r: (r / "samples" / "CAM_BACK" / "s05.jpg").unlink(), "CAM_BACK/s05.jpg: image of CAM_BACK"),
        (lambda r: (r / tiny.VERSION / "scene.json").write_text("[{"), "scene.json: table 'scene' is not valid JSON"),
    ],
)  # fmt: skip
def test_bad_input_gives_a_clear_error_and_no_output(dataset, tmp_path, damage, message):
    root = _broken_copy(dataset, tmp_path, damage)
    out = tmp_path / "rec"
    with pytest.raises(DatasetError) as e:
        convert_dataset(root, tiny.VERSION, out, progress=False)
    assert message in str(e.value)
    assert not out.exists() and not any(p.name.startswith(".rec") for p in tmp_path.iterdir())


def test_unknown_version_and_missing_version_folder(dataset, tmp_path):
    with pytest.raises(DatasetError, match=r"unknown dataset version 'v9'; valid: \['v1.0-mini'.*or 'v1.0-<name>'"):
        convert_dataset(dataset, "v9", tmp_path / "a", progress=False)
    with pytest.raises(DatasetError, match="v1.0-trainval: version folder not found"):
        convert_dataset(dataset, "v1.0-trainval", tmp_path / "b", progress=False)


def test_synthetic_version_needs_its_split_file(dataset, tmp_path):
    root = tmp_path / "ds"
    shutil.copytree(dataset, root)
    (root / tiny.VERSION).rename(root / "v1.0-synth")
    with pytest.raises(DatasetError, match="v1.0-synth/splits.json: split definition missing"):
        convert_dataset(root, "v1.0-synth", tmp_path / "a", progress=False)
    (root / "v1.0-synth" / "splits.json").write_text(json.dumps({"train": ["scene-9"], "val": []}))
    with pytest.raises(DatasetError, match=r"scenes \['scene-9'\] listed in the split are not in the scene table"):
        convert_dataset(root, "v1.0-synth", tmp_path / "a", progress=False)
    (root / "v1.0-synth" / "splits.json").write_text(json.dumps({"train": [], "val": [tiny.SCENE]}))
    m = convert_dataset(root, "v1.0-synth", tmp_path / "b", progress=False)
    assert m.counts == {"train": 0, "val": tiny.N_KEYFRAMES}


def test_records_without_images(dataset, tmp_path):
    from vad.data.keyframe import ConvertOptions

    m = convert_dataset(dataset, tiny.VERSION, tmp_path / "r", options=ConvertOptions(images=False), progress=False)
    r = RecordStore(tmp_path / "r").load("s00")
    assert m.dataroot == "" and r.camera_names == [] and r.cam_to_ego.shape == (0, 4, 4)


def test_cli_reports_errors_with_exit_code_2(dataset, tmp_path, capsys):
    from vad.cli import main

    assert main(["data", "convert", "--dataroot", str(dataset), "--version", "v9", "--out", str(tmp_path / "o")]) == 2
    assert "unknown dataset version" in capsys.readouterr().err
    assert main(["data", "convert", "--dataroot", str(dataset), "--version", tiny.VERSION, "--out", str(tmp_path / "o")]) == 0
    assert "wrote 12 records" in capsys.readouterr().out


def test_hazard_tags_from_the_scene_description(store):
    from vad.data.keyframe import hazard_tags

    assert hazard_tags("hazards: cut_in, lead_brake; route: turn left at a four-way junction") == ["cut_in", "lead_brake"]
    assert hazard_tags("hazards: none; route: follow a curvy road") == []
    assert hazard_tags("Parking lot, night") == []
    assert store.load("s00").extra["hazards"] == []


def test_record_overlay_draws_the_car_on_the_front_image(store, tmp_path):
    from PIL import Image

    from vad.data.overlay import draw_record_overlay

    out = draw_record_overlay(store, store.load("s00"), tmp_path / "o.png", tile_width=tiny.IMG_W)
    sheet = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert sheet.shape == (2 * tiny.IMG_H, 3 * tiny.IMG_W, 3)
    front = sheet[: tiny.IMG_H, tiny.IMG_W : 2 * tiny.IMG_W]  # CAM_FRONT is the top-middle tile
    back = sheet[tiny.IMG_H :, tiny.IMG_W : 2 * tiny.IMG_W]
    changed = lambda tile: (np.abs(tile - 120).sum(-1) > 60)[20:, :].sum()  # noqa: E731 (below the label text)
    assert changed(front) > 50 and changed(back) == 0  # the car and cone are ahead, nothing behind


def test_ego_status_from_the_can_bus_where_present(dataset, tmp_path):
    from vad.data.keyframe import ConvertOptions

    root = tmp_path / "ds"
    shutil.copytree(dataset, root)
    (root / "can_bus").mkdir()
    start = 1_000_000 - 200_000
    msgs = [{"utime": start + 20_000 * i, "vel": [7.0, 0.5, 0.0], "accel": [1.0, 0.2, 9.8],
             "rotation_rate": [0.0, 0.0, 0.3], "pos": [0, 0, 0], "orientation": [1, 0, 0, 0]}
            for i in range(250)]  # fmt: skip  (50 Hz from 0.8 s to 5.78 s: keyframes s00..s09)
    (root / "can_bus" / f"{tiny.SCENE}_pose.json").write_text(json.dumps(msgs))
    convert_dataset(root, tiny.VERSION, tmp_path / "r", progress=False)
    store = RecordStore(tmp_path / "r")
    np.testing.assert_allclose(store.load("s02").ego_status, [7.0, 0.5, 1.0, 0.2, 0.3])
    assert abs(store.load("s11").ego_status[0] - tiny.SPEED) < 0.1  # no CAN message near 6.5 s: from the poses
    convert_dataset(root, tiny.VERSION, tmp_path / "p", options=ConvertOptions(use_can_bus=False), progress=False)
    np.testing.assert_allclose(RecordStore(tmp_path / "p").load("s02").ego_status[0], tiny.SPEED, atol=1e-6)


def test_a_sample_token_naming_another_folder_writes_nothing_outside(dataset, tmp_path):
    from vad.data.record import RecordFormatError

    def damage(root):
        token = json.loads((root / tiny.VERSION / "sample.json").read_text())[0]["token"]
        for table in (root / tiny.VERSION).glob("*.json"):
            table.write_text(table.read_text().replace(token, "../../../escaped"))

    root = _broken_copy(dataset, tmp_path, damage)
    out = tmp_path / "deep" / "rec"
    with pytest.raises(RecordFormatError, match="sample.json: field 'token' '../../../escaped' is not a plain file"):
        convert_dataset(root, tiny.VERSION, out, progress=False)
    assert not list(tmp_path.rglob("escaped*")) and not out.exists()
