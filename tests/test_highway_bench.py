"""The highway-env benchmark (optional extra `sim`): skipped where highway-env is not installed."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("highway_env", reason="highway-env (optional extra 'sim') is not installed")


def test_intersection_episode_is_reproducible_and_the_filter_is_counted():
    from eval.highway.episode import run_episode

    a = run_episode("intersection", 3, "constant_velocity", "qp", seconds=3.0)
    b = run_episode("intersection", 3, "constant_velocity", "qp", seconds=3.0)
    timing = {"filter_ms_median", "filter_ms_p99"}  # wall time differs between runs; everything else must not
    assert {k: v for k, v in a.items() if k not in timing} == {k: v for k, v in b.items() if k not in timing}
    assert a["replans"] == 6 and sum(a["filter_status_counts"].values()) == 6
    assert 0.0 <= a["intervention_rate"] <= 1.0 and a["progress_m"] > 5.0


def test_idm_planner_follows_its_lane_on_the_highway():
    from eval.highway.env import make_env
    from eval.highway.planners import idm_plan
    from eval.highway.route import RouteLanes

    env = make_env("highway")
    env.reset(seed=1)
    u = env.unwrapped
    ego = u.vehicle
    route = RouteLanes.for_vehicle(env, ego)
    plan = idm_plan(route, ego, [], v0=25.0)  # free road: along the lane, speeding up to 25 m/s
    env.close()
    assert plan.shape == (6, 2) and np.all(np.diff(plan[:, 0]) > 0)
    assert np.abs(plan[:, 1]).max() < 0.5


def test_bench_highway_command_writes_the_summary(tmp_path):
    from vad.cli import main

    out = tmp_path / "hw"
    assert main(["bench", "highway", "--scenarios", "intersection", "--planners", "idm", "--filter", "none,qp",
                 "--episodes", "1", "--seconds", "2", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s["means"]) == {"intersection / idm + none", "intersection / idm + qp"}
    assert s["means"]["intersection / idm + none"]["intervention_rate"] is None
    assert main(["bench", "highway", "--scenarios", "moon", "--out", str(out)]) == 2


def test_the_filter_sees_the_egos_acceleration_and_yaw_rate():
    from eval.highway.env import make_env
    from eval.highway.scene import filter_input

    env = make_env("highway")
    env.reset(seed=1)
    u = env.unwrapped
    ego = u.vehicle
    env.step(np.array([-0.6, 0.2], dtype=np.float32))  # braking, steering left
    heading, speed = float(ego.heading), float(ego.speed)
    inp = filter_input(env, np.zeros((6, 2)))
    u.vehicle.step(0.01)  # highway-env's own integration over 10 ms, with the same action
    env.close()
    assert inp.ego.accel == pytest.approx(float(ego.action["acceleration"])) and inp.ego.accel < -1.0
    assert inp.ego.yaw_rate == pytest.approx((float(ego.heading) - heading) / 0.01, rel=1e-6)
    assert inp.ego.yaw_rate > 0.0 and inp.ego.speed == pytest.approx(speed)
