"""`vad data scenarionet`: real ScenarioNet files -> a records folder the RecordStore reads back."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from vad.cli import main
from vad.data.manifest import RecordStore

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SCENE = DATA / "nuscenes-mini-scenarionet" / "sd_nuscenes_v1.0-mini_scene-0757.pkl"


@pytest.mark.real_data
@pytest.mark.skipif(not SCENE.is_file(), reason=f"real nuScenes data not found at {SCENE}")
def test_converts_one_scene_into_readable_records(tmp_path):
    from vad.data.scenarionet import keyframes, load_scenario

    out = tmp_path / "records"
    assert main(["data", "scenarionet", "--input", str(SCENE), "--out", str(out)]) == 0
    store = RecordStore(out)
    tokens = store.tokens("all")
    kfs = list(keyframes(load_scenario(SCENE)))
    assert len(tokens) == len(kfs) == 41
    assert store.manifest.source == "scenarionet" and store.manifest.version == "v1.0-mini"
    assert store.tokens("train") == tokens  # scene-0757 is in the official mini_train split
    for i in (0, 20, 40):
        rec, kf = store.load(tokens[i]), kfs[i]
        np.testing.assert_allclose(rec.boxes, kf.boxes)
        np.testing.assert_allclose(rec.map_points, kf.map_points)
        np.testing.assert_array_equal(rec.ego_future_mask, kf.ego_future_mask)
        assert rec.camera_names == [] and rec.command == kf.command
    assert store.load(tokens[0]).prev_token == "" and store.load(tokens[0]).next_token == tokens[1]


def test_refused_file_stops_before_the_manifest(tmp_path, capsys):
    bad = tmp_path / "in" / "evil.pkl"
    bad.parent.mkdir()
    bad.write_bytes(pickle.dumps({"x": pickle.PickleError("not allowed")}))
    out = tmp_path / "records"
    assert main(["data", "scenarionet", "--input", str(bad.parent), "--out", str(out)]) == 2
    assert "evil.pkl" in capsys.readouterr().err
    assert not (out / "manifest.json").exists()


def _tiny_scenario(scenario_id: str) -> dict:
    """A 10-frame ScenarioNet scenario: the ego driving straight at 5 m/s, no agents, no map."""
    t = 10
    pos = np.stack([np.arange(t) * 0.5, np.zeros(t), np.zeros(t)], axis=1)
    ego = {"type": "VEHICLE", "metadata": {}, "state": {
        "position": pos, "heading": np.zeros(t), "velocity": np.tile([5.0, 0.0], (t, 1)), "valid": np.ones(t),
        "length": np.full((t, 1), 4.0), "width": np.full((t, 1), 1.8), "height": np.full((t, 1), 1.5)}}
    return {"metadata": {"sdc_id": "ego", "sample_rate": 0.1, "scenario_id": scenario_id}, "length": t,
            "tracks": {"ego": ego}, "map_features": {}}


def test_a_scenario_id_naming_another_folder_writes_nothing_outside(tmp_path, capsys):
    src = tmp_path / "in" / "evil.pkl"
    src.parent.mkdir()
    src.write_bytes(pickle.dumps(_tiny_scenario("../../../escaped")))
    out = tmp_path / "deep" / "records"
    assert main(["data", "scenarionet", "--input", str(src), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "evil.pkl" in err and "sample_token" in err and "not a plain file name" in err
    assert not list(tmp_path.rglob("escaped*")) and not out.exists()
    src.write_bytes(pickle.dumps(_tiny_scenario("scene-ok")))  # the same scenario with a plain id converts
    assert main(["data", "scenarionet", "--input", str(src), "--out", str(out), "--quiet"]) == 0
    assert RecordStore(out).tokens("all")[0] == "scene-ok_kf00"
