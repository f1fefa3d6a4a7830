"""`vad model summary` and `vad bench model` on the nano preset (small images to stay fast)."""

import json
from pathlib import Path

import pytest
from vad_model_cases import one_thread

from vad.cli import main

NANO = str(Path(__file__).resolve().parents[1] / "configs" / "nano.toml")
SMALL = ["--set", "data.image_size=[128, 64]"]
MODULES = ["backbone", "bev_encoder", "agent_head", "map_head", "motion_head", "planning_head"]


def test_model_summary_json(capsys):
    with one_thread():
        assert main(["model", "summary", "--config", NANO, *SMALL, "--json", "--device", "cpu", "--cameras", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    mods = out["modules"]
    assert list(mods) == [*MODULES, "total"]
    assert sum(mods[m]["params"] for m in MODULES) == mods["total"]["params"]
    assert all(mods[m]["macs"] > 0 for m in MODULES)
    assert mods["backbone"]["macs"] > mods["planning_head"]["macs"]
    assert mods["total"]["macs"] >= sum(mods[m]["macs"] for m in MODULES) * 0.999


def test_bench_model(capsys):
    with one_thread():
        assert main(["bench", "model", "--config", NANO, *SMALL, "--device", "cpu", "--warmup", "0", "--iters", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["module_ms"]) == set(MODULES)
    assert out["total_ms"] >= sum(out["module_ms"].values()) * 0.99
    assert out["fps"] == pytest.approx(1e3 / out["total_ms"])
    assert out["dtype"] == "float32"
