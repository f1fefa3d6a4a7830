"""`vad sim`: the bicycle, the tracker, the driving score, and a short seeded episode (reproducible)."""

from __future__ import annotations

import numpy as np
import pytest

from vad.sim.bicycle import BicycleState, step
from vad.sim.score import PENALTY, driving_score, route_completion
from vad.sim.tracker import control


def test_bicycle_drives_straight_and_turns_left_with_positive_steer():
    s = BicycleState(0.0, 0.0, 0.0, 5.0)
    for _ in range(10):
        s = step(s, 0.0, 0.0, 0.1)
    assert s.x == pytest.approx(5.0) and s.y == pytest.approx(0.0) and s.v == 5.0
    t = BicycleState(0.0, 0.0, 0.0, 5.0)
    for _ in range(10):
        t = step(t, 0.0, 0.2, 0.1)
    assert t.yaw > 0.3 and t.y > 0.5
    stop = step(BicycleState(0, 0, 0, 0.2), -8.0, 0.0, 0.1)
    assert stop.v == 0.0  # no reversing


def test_tracker_follows_an_offset_line_and_the_plan_speed():
    plan = np.stack([np.arange(1, 7) * 3.0, np.full(6, 1.0)], axis=1)  # 6 m/s, 1 m to the left
    s = BicycleState(0.0, 0.0, 0.0, 4.0)
    origin = np.zeros(2)
    for k in range(30):
        a, d = control(s, origin, plan, 0.5, 0.1 * k)
        s = step(s, a, d, 0.1)
    assert abs(s.y - 1.0) < 0.3
    assert abs(s.v - 6.0) < 0.5


def test_driving_score_multiplies_the_carla_coefficients():
    ds, pen = driving_score(0.8, ["pedestrian", "vehicle"], 1)
    assert pen == pytest.approx(0.5 * 0.6 * 0.7)
    assert ds == pytest.approx(0.8 * pen)
    assert driving_score(1.0, [], 0) == (1.0, 1.0)
    assert PENALTY["static"] == 0.65
    with pytest.raises(ValueError, match="valid"):
        driving_score(1.0, ["tree"], 0)
    assert route_completion(50.0, 100.0, 0.0, 50.0) == 0.5
    assert route_completion(200.0, 100.0, 50.0, 200.0) == pytest.approx(0.75)
    # 30 m along the route, then 30 m off it and off-road: half the distance driven was off-road
    assert route_completion(30.0, 60.0, 30.0, 60.0) == pytest.approx(0.25)
    assert route_completion(0.0, 60.0, 0.0, 0.0) == 0.0


@pytest.mark.slow
def test_short_episode_is_reproducible_and_scored():
    from vad.sim.episode import run_episode

    a = run_episode(1, 3, "privileged", "qp", seconds=3.0, keep_frames=True)
    b = run_episode(1, 3, "privileged", "qp", seconds=3.0)
    keys = ("route_completion", "progress_m", "collisions", "offroad_steps", "red_line_infractions",
            "filter_status_counts", "final_speed", "driving_score")
    assert {k: a.metrics[k] for k in keys} == {k: b.metrics[k] for k in keys}
    assert a.metrics["replans"] == 6 and sum(a.metrics["filter_status_counts"].values()) == 6
    assert 0.0 <= a.metrics["driving_score"] <= 1.0
    assert a.metrics["progress_m"] > 5.0  # it drives
    assert len(a.frames) == 6 and a.frames[0]["plan"].shape == (6, 2)
    c = run_episode(1, 3, "constant_velocity", "none", seconds=3.0)
    assert c.metrics["intervention_rate"] is None and c.metrics["filter_status_counts"] == {}


def test_unknown_planner_and_filter_list_valid_choices():
    from vad.sim.episode import run_episode
    from vad.sim.planners import make_planner

    with pytest.raises(ValueError, match="privileged"):
        make_planner("magic")
    with pytest.raises(ValueError, match="none, qp, nlp"):
        run_episode(0, 0, "privileged", "lqr", seconds=1.0)


def test_sim_command_refuses_bad_arguments(tmp_path, capsys):
    from vad.cli import main

    assert main(["sim", "--planner", "magic", "--out", str(tmp_path)]) == 2
    assert "valid choices" in capsys.readouterr().err
    assert main(["sim", "--planner", "vad", "--out", str(tmp_path)]) == 2
    assert "--ckpt" in capsys.readouterr().err
    assert main(["sim", "--filter", "lqr", "--out", str(tmp_path)]) == 2
    assert main(["sim", "--planner", "vad", "--ckpt", str(tmp_path / "missing.pt"), "--episodes", "1",
                 "--seconds", "0.5", "--out", str(tmp_path)]) == 2
    assert "missing.pt" in capsys.readouterr().err


def _ego_beside_its_route(offset: float):
    import math

    from vad.sim.episode import _scene
    from vad.sim.traffic import ReactiveTraffic

    scene = _scene(0, 0, 280.0)
    ego = scene.agents[0]
    x, y, h = ego.path.pose1(ego.s0)
    st = BicycleState(x - offset * math.sin(h), y + offset * math.cos(h), h, 8.0)
    traffic = ReactiveTraffic(scene.agents, scene.conflicts, st)
    traffic.set_ego(st)
    return traffic, st, h


def test_route_progress_is_frozen_while_the_ego_is_off_its_route():
    import math

    traffic, st, h = _ego_beside_its_route(10.0)  # 10 m beside the route, driving parallel to it
    assert not traffic.on_route
    for _ in range(20):
        st = BicycleState(st.x + 0.8 * math.cos(h), st.y + 0.8 * math.sin(h), h, 8.0)
        traffic.advance(st)
    assert not traffic.on_route
    assert traffic.progress == 0.0  # the world's IDM step does not move it on, nor do 16 m beside the route
    # back on the route: the 16 m beside it do not count, what it drives on it from there does
    st = BicycleState(st.x + 10.0 * math.sin(h), st.y - 10.0 * math.cos(h), h, 8.0)
    traffic.advance(st)
    assert traffic.on_route and traffic.progress == 0.0
    for _ in range(10):
        st = BicycleState(st.x + 0.4 * math.cos(h), st.y + 0.4 * math.sin(h), h, 8.0)
        traffic.advance(st)
    assert traffic.progress == pytest.approx(4.0, abs=0.3)


def test_route_progress_on_the_route_is_the_projection():
    import math

    traffic, st, h = _ego_beside_its_route(0.5)
    for _ in range(10):
        st = BicycleState(st.x + 0.4 * math.cos(h), st.y + 0.4 * math.sin(h), h, 8.0)  # slower than 8 m/s
        traffic.advance(st)
    assert traffic.on_route and traffic.progress == pytest.approx(4.0, abs=0.3)


@pytest.mark.parametrize("plan_accel", [-4.0, -2.0, 1.0])
def test_tracker_follows_the_plans_acceleration(plan_accel):
    """Replanned every 0.5 s from the current speed, a plan of constant acceleration is driven at about that
    acceleration (a P controller alone lags: it reached about half of it)."""
    s = BicycleState(0.0, 0.0, 0.0, 10.0)
    t = 0.5 * np.arange(1, 7)
    for _ in range(4):
        v0 = s.v
        stop = v0 / -plan_accel if plan_accel < 0 else np.inf
        tt = np.minimum(t, stop)
        plan = np.stack([s.x + v0 * tt + 0.5 * plan_accel * tt**2, np.zeros(6)], axis=1)
        origin = np.array([s.x, s.y])
        for k in range(5):
            a, d = control(s, origin, plan, 0.5, 0.1 * k)
            s = step(s, a, d, 0.1)
    achieved = (s.v - 10.0) / 2.0
    assert achieved == pytest.approx(plan_accel, rel=0.15)
