"""Hand-made scenes for tests, examples and the benchmark (t0 ego frame, 6 steps of 0.5 s).

A straight road along +x: boundaries, dividers and agents placed to exercise one constraint each.
"""

from __future__ import annotations

import numpy as np

from safety.input import BOUNDARY, DIVIDER, EgoState, FilterInput

T, DT = 6, 0.5


def straight_plan(speed: float, T: int = T, dt: float = DT, lateral: float = 0.0) -> np.ndarray:
    """(T, 2) constant-speed plan along +x."""
    x = speed * dt * np.arange(1, T + 1)
    return np.stack([x, np.full(T, lateral)], 1)


def _line(x0: float, x1: float, y0: float, y1: float | None = None, n: int = 20) -> np.ndarray:
    return np.stack([np.linspace(x0, x1, n), np.linspace(y0, y0 if y1 is None else y1, n)], 1)


def scene(plan, speed, agents=(), map_elems=(), token="", accel=0.0) -> FilterInput:
    """agents: (box [x, y, l, w, yaw], traj (T, 2) or None); map_elems: (label, points)."""
    N = len(agents)
    boxes = np.array([a[0] for a in agents], np.float64).reshape(N, 5)
    trajs = np.zeros((N, 1, len(plan), 2))
    for i, (box, traj) in enumerate(agents):
        trajs[i, 0] = np.repeat(np.asarray(box[:2])[None], len(plan), 0) if traj is None else traj
    return FilterInput(plan=np.asarray(plan, np.float64), ego=EgoState(speed=speed, accel=accel), dt=DT,
                       token=token, agent_boxes=boxes, agent_scores=np.full(N, 0.9),
                       agent_labels=tuple("car" for _ in range(N)), mode_trajs=trajs,
                       mode_probs=np.ones((N, 1)), mode_mask=np.ones((N, 1), bool),
                       map_points=tuple(np.asarray(p, np.float64) for _, p in map_elems),
                       map_labels=np.array([lab for lab, _ in map_elems], np.int64),
                       map_scores=np.full(len(map_elems), 0.9))


def one_lane_road(half_width: float = 3.0) -> list:
    return [(BOUNDARY, _line(-10, 60, -half_width)), (BOUNDARY, _line(-10, 60, half_width))]


def stopped_vehicle() -> FilterInput:
    """A stopped car 20 m ahead in a one-lane road; the raw plan drives through it at 8 m/s."""
    car = ([20.0, 0.0, 4.5, 1.9, 0.0], None)
    return scene(straight_plan(8.0), 8.0, [car], one_lane_road(), "stopped_vehicle")


def cut_in() -> FilterInput:
    """A car from the left lane cuts in ahead of the ego, slower than it."""
    t = np.arange(1, T + 1) * DT
    traj = np.stack([14.0 + 7.0 * t, np.maximum(3.5 - 1.75 * t, 0.0)], 1)
    car = ([14.0, 3.5, 4.5, 1.9, -0.2], traj)
    road = [(BOUNDARY, _line(-10, 60, -3.0)), (BOUNDARY, _line(-10, 60, 6.5)), (DIVIDER, _line(-10, 60, 1.75))]
    return scene(straight_plan(10.0), 10.0, [car], road, "cut_in")


def boundary_right() -> FilterInput:
    """The right boundary closes in from 3.0 m to 1.6 m from the lane centre; the plan must move left."""
    pts = np.vstack([_line(-10, 8, -3.0, n=10), _line(10, 40, -1.6, n=10)])
    road = [(BOUNDARY, pts), (BOUNDARY, _line(-10, 60, 5.0))]
    return scene(straight_plan(6.0), 6.0, [], road, "boundary_right")


def oncoming_divider() -> FilterInput:
    """A divider 1.2 m to the left; the raw plan cuts across it at 40 degrees; the heading must be held."""
    ang = np.radians(40.0)
    s = 5.0 * DT * np.arange(1, T + 1)
    plan = np.stack([s * np.cos(ang), s * np.sin(ang)], 1)
    div = _line(60, -10, 1.2)  # drawn in the oncoming direction (direction is modulo pi)
    road = [(DIVIDER, div), (BOUNDARY, _line(-10, 60, -3.0))]
    return scene(plan, 5.0, [], road, "oncoming_divider")


def touching_at_t0() -> FilterInput:
    """An agent whose box already overlaps the ego footprint at t0."""
    car = ([3.0, 0.8, 4.5, 1.9, 0.0], None)
    return scene(straight_plan(5.0), 5.0, [car], one_lane_road(), "touching_at_t0")


def free_road() -> FilterInput:
    """Nothing in the way: the plan comes back unchanged."""
    return scene(straight_plan(8.0), 8.0, [([40.0, 8.0, 4.5, 1.9, 0.0], None)], one_lane_road(), "free_road")


ALL = {f.__name__: f for f in (stopped_vehicle, cut_in, boundary_right, oncoming_divider, touching_at_t0, free_road)}
