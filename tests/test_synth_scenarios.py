"""Scenes: every hazard happens (and its actor acts) within the first six scenes; the ego stays safe."""

from __future__ import annotations

import numpy as np
import pytest

from vad.synth.config import SynthConfig
from vad.synth.generate import scene_locations, simulate_scene, split_scenes
from vad.synth.scenario import HAZARDS, scene_spec
from vad.synth.world import build_location


def test_scene_cycles_cover_hazards_and_turns():
    specs = [scene_spec(i) for i in range(6)]
    assert {h for h, _ in specs} - {None} == set(HAZARDS)
    assert {t for _, t in specs} == {"left", "right", "straight"}


@pytest.mark.slow
def test_every_hazard_is_acted_out():
    cfg = SynthConfig(seed=0)
    loc = build_location("boston-seaport", cfg.seed, cfg.tile_size)
    seen = {}
    for i in range(6):
        plan, traj, check, _ = simulate_scene(loc, i, cfg)
        assert check.ok, (i, check)
        for hz in plan.hazards:
            seen[hz["type"]] = True
            j = hz["agent"]
            ego_speed = traj.speed[:, 0]
            if hz["type"] == "cut_in":
                assert f"lane_change/{j}" in traj.events
            elif hz["type"] == "lead_brake":
                assert f"brake/{j}" in traj.events
                assert ego_speed.min() < 0.7 * ego_speed.max()  # the ego had to slow down
            elif hz["type"] == "ped_step_out":
                assert f"walk/{j}" in traj.events
            elif hz["type"] == "stopped_vehicle":
                assert plan.agents[j].kind == "static"
            elif hz["type"] == "narrow_road":
                assert plan.tile.kind == "narrow" and hz["details"]["lane_width"] < 3.0
        # the ego moves like a car: bounded speed and acceleration
        acc = np.diff(traj.speed[:, 0]) / 0.1
        assert traj.speed[:, 0].max() < 14.0 and acc.max() <= 1.5 + 1e-9 and acc.min() >= -8.0 - 1e-9
    assert set(seen) == set(HAZARDS)


def test_splits_and_locations():
    names = [f"s{i}" for i in range(7)]
    sp = split_scenes(names, 5)
    assert sp["val"] == ["s4"] and len(sp["train"]) == 6
    assert split_scenes(["a", "b"], 5) == {"train": ["a"], "val": ["b"]}
    assert split_scenes(["a"], 5) == {"train": ["a"], "val": []}
    locs = scene_locations(SynthConfig(scenes=24))
    assert len(set(locs)) == 4 and len(locs) == 24
    assert len(set(scene_locations(SynthConfig(scenes=2)))) == 1
