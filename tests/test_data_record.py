"""Scene record format: round trip, records without images, and a clear error for each kind of bad file."""

import io
import json

import numpy as np
import pytest

from vad.data.manifest import Manifest, RecordStore, load_manifest, save_manifest
from vad.data.record import (
    FORMAT_VERSION,
    RecordFormatError,
    SceneRecord,
    load_record,
    record_path,
    save_record,
)


def make_record(n_cams: int = 6, n_agents: int = 3, n_map: int = 2, seed: int = 0) -> SceneRecord:
    rng = np.random.default_rng(seed)
    return SceneRecord(
        sample_token="tok1", scene_token="scn", scene_name="scene-0001", prev_token="", next_token="tok2",
        timestamp=123456789, camera_names=[f"CAM_{i}" for i in range(n_cams)],
        image_paths=[f"samples/CAM_{i}/x.jpg" for i in range(n_cams)],
        image_sizes=np.tile([1600, 900], (n_cams, 1)), intrinsics=rng.normal(size=(n_cams, 3, 3)),
        cam_to_ego=rng.normal(size=(n_cams, 4, 4)), ego_to_global=np.eye(4), ego_status=rng.normal(size=5),
        command=1, ego_history=rng.normal(size=(4, 2)), ego_history_mask=np.array([False, True, True, True]),
        ego_future=rng.normal(size=(6, 2)), ego_future_mask=np.ones(6, bool), boxes=rng.normal(size=(n_agents, 9)),
        labels=np.arange(n_agents) % 10, instance_tokens=[f"i{i}" for i in range(n_agents)],
        agent_future=rng.normal(size=(n_agents, 6, 2)), agent_future_mask=rng.random((n_agents, 6)) > 0.5,
        map_points=rng.normal(size=(n_map, 20, 2)), map_labels=np.arange(n_map) % 3, extra={"hazards": ["cut_in"]},
    )  # fmt: skip


def test_round_trip_is_exact(tmp_path):
    rec = make_record()
    path = save_record(record_path(tmp_path, rec.sample_token), rec)
    back = load_record(path)
    for name, value in vars(rec).items():
        got = getattr(back, name)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(got, value, err_msg=name)
        else:
            assert got == value, name
    assert back.labels.dtype == np.int64 and back.agent_future_mask.dtype == bool
    assert not any(p.name.startswith(".") for p in path.parent.iterdir())  # no temporary file left


def test_record_without_images_and_without_agents_or_map(tmp_path):
    rec = make_record(n_cams=0, n_agents=0, n_map=0)
    back = load_record(save_record(tmp_path / "r.npz", rec))
    assert back.intrinsics.shape == (0, 3, 3) and back.boxes.shape == (0, 9)
    assert back.agent_future.shape == (0, 6, 2) and back.map_points.shape == (0, 20, 2)


def test_empty_lists_are_accepted_for_empty_fields(tmp_path):
    rec = make_record(n_cams=0, n_agents=0, n_map=0)
    rec.boxes, rec.labels, rec.agent_future, rec.agent_future_mask = [], [], [], []
    rec.map_points, rec.map_labels, rec.intrinsics = [], [], []
    assert load_record(save_record(tmp_path / "r.npz", rec)).boxes.shape == (0, 9)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("boxes", np.zeros((3, 7)), "field 'boxes' has shape (3, 7), expected (3, 9)"),
        ("ego_future", np.zeros((5, 2)), "field 'ego_future' has shape (5, 2), expected (6, 2)"),
        ("ego_future_mask", np.ones(6), "field 'ego_future_mask' has dtype float64, expected bool"),
        ("labels", np.zeros(3), "field 'labels' has dtype float64, expected an integer"),
        ("ego_status", np.full(5, np.nan), "field 'ego_status' holds non-finite values"),
        ("image_paths", ["a.jpg"], "field 'image_paths' has 1 entries, expected 6"),
        ("instance_tokens", ["a"], "field 'boxes' has shape (3, 9), expected (1, 9)"),
    ],
)
def test_save_refuses_bad_fields_naming_file_and_field(tmp_path, field, value, message):
    rec = make_record()
    setattr(rec, field, value)
    with pytest.raises(RecordFormatError) as e:
        save_record(tmp_path / "bad.npz", rec)
    assert message in str(e.value) and "bad.npz" in str(e.value)
    assert not (tmp_path / "bad.npz").exists()


def _rewrite(path, drop=None, meta_update=None, replace=None):
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    meta.update(meta_update or {})
    if drop in meta:
        del meta[drop]
    data.pop(drop, None)
    data.update(replace or {})
    data["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez(buf, **data)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(meta_update={"format_version": FORMAT_VERSION + 1}), f"record format version {FORMAT_VERSION + 1}"),
        (dict(drop="map_labels"), "field 'map_labels' missing"),
        (dict(drop="scene_token"), "field 'scene_token' missing"),
        (dict(replace={"agent_future": np.zeros((3, 5, 2))}), "field 'agent_future' has shape (3, 5, 2)"),
        (dict(meta_update={"command": "left"}), "field 'command' must be an integer"),
    ],
)
def test_load_refuses_bad_files_naming_file_and_field(tmp_path, change, message):
    path = save_record(tmp_path / "r.npz", make_record())
    _rewrite(path, **change)
    with pytest.raises(RecordFormatError) as e:
        load_record(path)
    assert message in str(e.value) and str(path) in str(e.value)


def test_load_refuses_missing_corrupt_and_pickled_files(tmp_path):
    with pytest.raises(RecordFormatError, match="not found"):
        load_record(tmp_path / "nope.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(RecordFormatError, match="junk.npz: not a readable record"):
        load_record(tmp_path / "junk.npz")
    buf = io.BytesIO()
    np.savez(buf, meta=np.array([{"a": 1}], dtype=object))  # an object array needs pickle
    (tmp_path / "obj.npz").write_bytes(buf.getvalue())
    with pytest.raises(RecordFormatError, match="obj.npz"):
        load_record(tmp_path / "obj.npz")


def test_manifest_round_trip_and_store(tmp_path):
    rec = make_record()
    save_record(record_path(tmp_path, rec.sample_token), rec)
    save_manifest(tmp_path, Manifest(source="nuscenes", version="v1.0-mini", dataroot="/data", splits={"train": ["tok1"]}))
    m = load_manifest(tmp_path)
    assert m.counts == {"train": 1} and m.tokens("train") == ["tok1"]
    with pytest.raises(KeyError, match="unknown split 'val'.*train"):
        m.tokens("val")
    store = RecordStore(tmp_path)
    assert str(store.image_path(store.load("tok1"), 0)) == "/data/samples/CAM_0/x.jpg"
    assert str(RecordStore(tmp_path, dataroot="/moved").image_path(rec, 0)) == "/moved/samples/CAM_0/x.jpg"


@pytest.mark.parametrize(
    "content, message",
    [
        (None, "manifest not found"),
        ("{", "not valid JSON"),
        (json.dumps({"format_version": 0}), "records format version 0"),
        (json.dumps({"format_version": FORMAT_VERSION, "source": "x", "version": "v", "dataroot": ""}), "field 'splits' missing"),
        (json.dumps({"format_version": FORMAT_VERSION, "source": "x", "version": "v", "dataroot": "", "splits": {"a": [1]}}),
         "field 'splits.a' must be a list of sample tokens"),
    ],
)  # fmt: skip
def test_bad_manifest_errors_name_the_file(tmp_path, content, message):
    if content is not None:
        (tmp_path / "manifest.json").write_text(content)
    with pytest.raises(RecordFormatError) as e:
        load_manifest(tmp_path)
    assert message in str(e.value) and "manifest.json" in str(e.value)


@pytest.mark.parametrize("token", ["../../escaped", "/tmp/escaped", "a/b", "..", "", "a\\b"])
def test_a_token_that_is_not_a_plain_name_never_leaves_the_records_folder(tmp_path, token):
    rec = make_record()
    rec.sample_token = token
    with pytest.raises(RecordFormatError, match="field 'sample_token'.*not a plain file name"):
        save_record(tmp_path / "r.npz", rec)
    with pytest.raises(RecordFormatError, match="not a plain file name"):
        record_path(tmp_path / "records_dir", token)
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"format_version": FORMAT_VERSION, "source": "x", "version": "v", "dataroot": "", "splits": {"val": [token]}}))
    with pytest.raises(RecordFormatError, match="manifest.json: field 'splits.val' holds the sample token"):
        load_manifest(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["manifest.json"]


def test_a_header_naming_a_huge_array_is_a_clear_error(tmp_path):
    import zipfile

    from numpy.lib import format as npy_format

    header = io.BytesIO()
    npy_format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**13,)})
    with zipfile.ZipFile(tmp_path / "huge.npz", "w") as z:  # a few bytes that name 80 TB of floats
        z.writestr("meta.npy", header.getvalue())
    with pytest.raises(RecordFormatError, match="huge.npz: not a readable record"):
        load_record(tmp_path / "huge.npz")
