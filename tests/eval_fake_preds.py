"""Fake but valid inputs of `vad eval` built from a records folder: predictions (GT plan + noise, GT perception)
and plans filtered by the real safety filter. Shared by the tests/test_eval_*.py modules."""

from __future__ import annotations

import json

import numpy as np

from eval.oracle import hold_last_valid, oracle_agents, oracle_map


def all_tokens(store) -> list[str]:
    return [t for s in store.manifest.splits for t in store.tokens(s)]


def write_fake_preds(store, path, noise: float, seed: int) -> None:
    """Every record as a predictions line: the GT ego path + noise growing to `noise` [m] at 3 s; GT agents
    (score 0.9) and map (score 0.8) as the perception."""
    rng = np.random.default_rng(seed)
    with open(path, "w") as f:
        for tok in all_tokens(store):
            r = store.load(tok)
            gt = hold_last_valid(r.ego_future, r.ego_future_mask, np.zeros(2))
            plan = gt + rng.normal(0.0, noise, gt.shape) * np.linspace(1 / 6, 1.0, 6)[:, None]
            agents = oracle_agents(r)
            for a in agents:
                a["score"] = 0.9
            polylines = oracle_map(r)
            for m in polylines:
                m["score"] = 0.8
            line = {"token": tok, "scene_token": r.scene_token, "dt": 0.5, "command": int(r.command),
                    "ego": {"speed": float(r.ego_status[0]), "accel": 0.0, "yaw_rate": 0.0},
                    "plan": plan.tolist(), "agents": agents, "map": polylines}
            f.write(json.dumps(line) + "\n")


def run_filter(scenes_path, out_path, backend: str = "qp") -> None:
    """`vad filter --scenes scenes_path --out out_path`, in process."""
    from safety import FilterConfig, SafetyFilter
    from safety.scene_io import read_scenes, result_to_json, write_jsonl

    filt = SafetyFilter(FilterConfig(backend=backend))
    write_jsonl(out_path, (result_to_json(filt.filter(line.scene)) for line in read_scenes(scenes_path)))
