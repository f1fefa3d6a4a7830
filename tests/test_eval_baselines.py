"""The constant-velocity and constant-turn-rate planners on hand-made histories."""

import numpy as np
import pytest

from eval.baselines import constant_turn_rate, constant_velocity, plan_of, status_ctra, status_velocity

DT = 0.5


def test_constant_velocity_extrapolates_the_last_step():
    hist = np.array([[-8.0, 0.0], [-6.0, 0.0], [-4.0, 0.0], [-2.0, 0.0]])  # 4 m/s straight
    plan = constant_velocity(hist, np.ones(4, bool))
    np.testing.assert_allclose(plan, np.stack([2.0 * np.arange(1, 7), np.zeros(6)], 1))


def test_no_history_means_standing_still():
    assert np.all(constant_velocity(np.zeros((4, 2)), np.zeros(4, bool)) == 0)


def test_constant_turn_rate_follows_the_circle():
    r, w, v = 10.0, 0.2, 2.0  # radius [m], turn rate [rad/s], speed [m/s]
    t = np.arange(-4, 1) * DT
    ang = w * t  # heading, zero at t0; positions on a left-turning circle through the origin
    pts = np.stack([r * np.sin(ang), r * (1 - np.cos(ang))], 1)
    hist = pts[:-1]
    plan = constant_turn_rate(hist, np.ones(4, bool))
    tf = np.arange(1, 7) * DT
    expect = np.stack([r * np.sin(w * tf), r * (1 - np.cos(w * tf))], 1)
    assert v == pytest.approx(r * w)
    np.testing.assert_allclose(plan, expect, atol=1e-9)


def test_unknown_planner_lists_the_choices():
    with pytest.raises(ValueError, match="constant_velocity"):
        plan_of("oracle", np.zeros((4, 2)), np.ones(4, bool))


def test_status_velocity_holds_the_t0_velocity():
    plan = status_velocity(np.array([8.0, -0.5, 3.0, 0.0, 0.1]))  # vx, vy, ax, ay, yaw rate: only v is used
    np.testing.assert_allclose(plan, np.arange(1, 7)[:, None] * DT * np.array([[8.0, -0.5]]))
    with pytest.raises(ValueError, match="needs the ego status"):
        plan_of("status_velocity", np.zeros((4, 2)), np.ones(4, bool))


def test_status_ctra_brakes_to_a_stop_and_follows_the_turn():
    stop = status_ctra(np.array([4.0, 0.0, -2.0, 0.0, 0.0]))  # 4 m/s braking at 2 m/s^2: stops after 4 m
    np.testing.assert_allclose(stop[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(stop[[0, 1], 0], [1.75, 3.0], atol=1e-9)  # s = v t - t^2 at 0.5 s and 1 s
    np.testing.assert_allclose(stop[3:, 0], 4.0, atol=1e-9)
    v, w = 5.0, 0.25  # a circle of radius v / w = 20 m
    turn = status_ctra(np.array([v, 0.0, 0.0, 0.0, w]))
    tf = np.arange(1, 7) * DT
    np.testing.assert_allclose(turn, np.stack([20 * np.sin(w * tf), 20 * (1 - np.cos(w * tf))], 1), atol=1e-3)
