"""`vad bench real` on real nuScenes keyframes (skipped without ../shared/data), and its building blocks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from eval.real.drivable import DrivableAreaError, DrivableAreas, load_geojson_area, offroad_steps
from eval.real.perturb import expert_plan, keyframe_rng, lateral_offset, perturbed_experts, speed_scale

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SCENE = DATA / "nuscenes-mini-scenarionet" / "sd_nuscenes_v1.0-mini_scene-0061.pkl"
MAPS = DATA / "nuscenes-maps" / "drivable-area"


def _straight(n: int = 6, v: float = 5.0) -> np.ndarray:
    return np.stack([v * 0.5 * np.arange(1, n + 1), np.zeros(n)], axis=1)


def test_lateral_offset_ramps_to_the_offset_at_the_end():
    plan = _straight()
    out = lateral_offset(plan, -1.5)
    np.testing.assert_allclose(out[:, 0], plan[:, 0])
    np.testing.assert_allclose(out[:, 1], -1.5 * np.arange(1, 7) / 6)
    standing = np.zeros((6, 2))
    np.testing.assert_allclose(lateral_offset(standing, 2.0), standing)  # no sideways crabbing


def test_speed_scale_keeps_the_path_and_scales_distance():
    plan = _straight()
    np.testing.assert_allclose(speed_scale(plan, 0.5)[:, 0], 0.5 * plan[:, 0])
    np.testing.assert_allclose(speed_scale(plan, 1.4)[:, 0], 1.4 * plan[:, 0])  # past the end: straight on
    turn = np.array([[1.0, 0], [2, 0], [2, 1], [2, 2], [2, 3], [2, 4]])
    half = speed_scale(turn, 0.5)
    assert np.allclose(half[3], [2.0, 0.0])  # 2 m along the L-shaped path


def test_expert_plan_extrapolates_unannotated_steps():
    fut = _straight()
    mask = np.array([1, 1, 1, 0, 0, 0], bool)
    out = expert_plan(np.where(mask[:, None], fut, 0.0), mask, 0.5)
    np.testing.assert_allclose(out, fut)


def test_perturbations_are_seeded_per_keyframe():
    e = _straight()
    a = perturbed_experts(e, keyframe_rng(0, "tok"))
    b = perturbed_experts(e, keyframe_rng(0, "tok"))
    c = perturbed_experts(e, keyframe_rng(1, "tok"))
    assert a["expert_lateral"][1] == b["expert_lateral"][1] != c["expert_lateral"][1]
    assert 0.5 <= abs(a["expert_lateral"][1]) <= 2.0 and 0.6 <= a["expert_speed"][1] <= 1.4


def _square_map(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    geo = {"type": "MultiPolygon", "coordinates": [[[[90, 95], [130, 95], [130, 105], [90, 105], [90, 95]]]]}
    (folder / "boston_drivable_area.json").write_text(json.dumps(geo))
    return folder


def test_drivable_area_is_moved_into_the_ego_frame(tmp_path):
    areas = DrivableAreas(_square_map(tmp_path))
    yaw = math.pi / 2  # ego at (100, 100) facing +y (north): the road (along x) lies across its path
    pose = np.eye(4)
    pose[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    pose[:2, 3] = [100.0, 100.0]
    local = areas.local_if_mapped("boston-seaport", pose)
    assert local is not None
    # the road runs along global x, 10 m wide: in the ego frame it spans x in [-5, 5] (ahead / behind)
    creep = _straight(6, 0.4)  # rear axle up to 1.2 m ahead: the front bumper (+3.34 m) stays within 5 m
    assert not offroad_steps(creep, local).any()
    forward = _straight(6, 4.0)  # 2, 4, ... 12 m ahead: the front bumper is past the road edge
    assert offroad_steps(forward, local).all()
    pose[:2, 3] = [0.0, 0.0]
    assert areas.local_if_mapped("boston-seaport", pose) is None  # not mapped there


def test_drivable_area_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text(json.dumps({"type": "Point", "coordinates": [0, 0]}))
    with pytest.raises(DrivableAreaError, match="x.json.*'type'"):
        load_geojson_area(bad)
    bad.write_text("{")
    with pytest.raises(DrivableAreaError, match="not valid JSON"):
        load_geojson_area(bad)
    with pytest.raises(DrivableAreaError, match="valid"):
        DrivableAreas(tmp_path).area("mars")


@pytest.mark.slow
@pytest.mark.skipif(not SCENE.is_file() or not MAPS.is_dir(), reason=f"real nuScenes data not found in {DATA}")
def test_bench_real_on_two_keyframes(tmp_path):
    from vad.cli import main

    records = tmp_path / "records"
    assert main(["data", "scenarionet", "--input", str(SCENE), "--out", str(records)]) == 0
    out = tmp_path / "bench"
    assert main(["bench", "real", "--data", str(records), "--out", str(out), "--maps", str(MAPS),
                 "--max-keyframes", "2", "--worst", "2", "--nlp-stride", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    check = summary["expert_check"]
    assert check["keyframes"] == 2 and check["expert_l2_max_m"] == 0.0
    for label in ("expert + QP", "expert + NLP"):
        assert check[label]["filtered"] == 2
        if check[label]["gt_ok"]:
            assert check[label]["unchanged_where_ok"] == 1.0
    rows = (out / "rows.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 5 * 3  # header + keyframes x planners x (raw, QP, NLP)
    s = summary["summaries"]
    assert s["expert"]["l2_stp3_3s"] == 0.0
    assert s["expert"]["offroad_stp3_3s"] is not None  # scene-0061 lies on the mapped area
    assert s["constant_velocity + QP"]["latency_median_ms"] > 0
    assert "| constant_turn_rate + NLP |" in (out / "report.md").read_text()
    assert (out / "worst_01.png").stat().st_size > 1000 and (out / "worst_02.png").is_file()


def test_bench_real_refuses_a_folder_without_manifest(tmp_path, capsys):
    from vad.cli import main

    assert main(["bench", "real", "--data", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "manifest.json" in capsys.readouterr().err
