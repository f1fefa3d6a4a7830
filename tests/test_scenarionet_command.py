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
