"""Random scenes for the property test, the benchmark and the filter's warm-up: a road, agents around it,
a raw plan along it.

`random_scene(rng, n_agents, n_map)` draws a gently curving plan at a random speed, boundaries on both
sides (sometimes close), dividers, and agents moving at random, a fraction of them close to the plan.
"""

from __future__ import annotations

import numpy as np

from safety.input import BOUNDARY, DIVIDER, PED_CROSSING, EgoState, FilterInput


def _road_line(rng, offset: float, n: int = 20) -> np.ndarray:
    x = np.linspace(-20.0, 60.0, n)
    bend = rng.uniform(-0.0015, 0.0015)  # [1/m] gentle: at most ~1.4 m off at 30 m
    return np.stack([x, offset + bend * x**2 + rng.normal(0.0, 0.02, n)], 1)


def random_scene(rng: np.random.Generator, n_agents: int = 4, n_map: int = 6, T: int = 6, dt: float = 0.5,
                 token: str = "", near_fraction: float = 0.5) -> FilterInput:
    """`near_fraction`: probability that an agent is placed close to the plan (else anywhere in range)."""
    speed = float(rng.uniform(0.0, 14.0))
    accel = float(rng.uniform(-1.0, 1.0))
    kappa = float(rng.uniform(-0.005, 0.005))
    t = dt * np.arange(1, T + 1)
    s = np.maximum(speed * t + 0.5 * accel * t**2, 0.0)
    if speed + accel * t[-1] < 0:  # stops: hold the stop position
        s = np.maximum.accumulate(s)
    heading = kappa * s
    plan = np.stack([np.cumsum(np.diff(np.concatenate([[0], s])) * np.cos(heading - kappa * 0.5 * np.diff(
        np.concatenate([[0], s])))), np.cumsum(np.diff(np.concatenate([[0], s])) * np.sin(
            heading - kappa * 0.5 * np.diff(np.concatenate([[0], s]))))], 1)
    boxes = np.zeros((n_agents, 5))
    trajs = np.zeros((n_agents, 2, T, 2))
    probs = np.zeros((n_agents, 2))
    for i in range(n_agents):
        near = rng.random() < near_fraction  # close to the plan, or anywhere in the perception range
        for _ in range(20):  # not on top of the ego at t0 (that is its own hand-made case)
            x = rng.uniform(-10.0, 45.0) if near else rng.uniform(-30.0, 60.0)
            y = rng.uniform(-8.0, 8.0) if near else rng.uniform(-15.0, 15.0)
            if abs(x - 1.3) > 6.0 or abs(y) > 3.0:
                break
        oncoming = rng.random() < 0.2  # oncoming traffic keeps to the left lane
        y = rng.uniform(3.5, 8.0) if oncoming else y
        yaw = (np.pi if oncoming else 0.0) + rng.normal(0.0, 0.2)
        length, width = rng.uniform(3.5, 5.5), rng.uniform(1.6, 2.2)
        boxes[i] = [x, y, length, width, yaw]
        v = rng.uniform(0.0, 10.0) if rng.random() < 0.7 else 0.0
        for k in range(2):
            yk = yaw + (0.0 if k == 0 else rng.normal(0.0, 0.3))
            trajs[i, k] = np.stack([x + v * np.cos(yk) * t, y + v * np.sin(yk) * t], 1)
        p0 = rng.uniform(0.5, 0.9)
        probs[i] = [p0, 1.0 - p0]
    pts, labels = [], []
    right, left = -rng.uniform(2.6, 5.0), rng.uniform(2.6, 8.0)
    for j in range(n_map):
        kind = j % 3
        if kind == 0:
            pts.append(_road_line(rng, right if j % 2 == 0 else left + 3.0 * (j // 6)))
            labels.append(BOUNDARY)
        elif kind == 1:
            pts.append(_road_line(rng, rng.uniform(right + 2.0, left)))
            labels.append(DIVIDER)
        else:
            x0 = rng.uniform(5.0, 40.0)
            pts.append(np.stack([np.full(20, x0), np.linspace(right, left, 20)], 1))
            labels.append(PED_CROSSING)
    return FilterInput(plan=plan, ego=EgoState(speed=speed, accel=accel), dt=dt, token=token, agent_boxes=boxes,
                       agent_scores=rng.uniform(0.3, 1.0, n_agents), agent_labels=tuple("car" for _ in range(n_agents)),
                       mode_trajs=trajs, mode_probs=probs, mode_mask=np.ones((n_agents, 2), bool),
                       map_points=tuple(pts), map_labels=np.asarray(labels, np.int64),
                       map_scores=rng.uniform(0.3, 1.0, n_map))
