"""One seeded closed-loop episode in the synthetic world, and its metrics.

Episode i of seed S: the synthetic world's scene planner (vad.synth.scenario.plan_scene) on location
LOCATIONS[i % 4] of the map built with seed S, scene index i, random stream (S, i): the same scenes, hazards
and routes `vad data synth` draws. The ego starts where that scene's ego starts; the traffic is the world's
(vad.sim.traffic.ReactiveTraffic). Every `REPLAN_EVERY` 10 Hz steps (2 Hz) the planner sees the scene
(vad.sim.scene_view), its plan is optionally filtered, and the tracker follows it until the next replan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vad.conventions import DT
from vad.sim.bicycle import BicycleState, step
from vad.sim.filter_tally import FilterTally
from vad.sim.infractions import InfractionChecker
from vad.sim.planners import PLANNERS, make_planner
from vad.sim.scene_view import ego_to_world, filter_input, map_lines, scene_view
from vad.sim.score import driving_score, route_completion
from vad.sim.tracker import control
from vad.synth.simulate import SIM_DT, Simulator

REPLAN_EVERY = int(round(DT / SIM_DT))  # 10 Hz steps per replan (2 Hz)
FILTERS = ("none", "qp", "nlp")


@dataclass
class EpisodeResult:
    episode: int
    seed: int
    planner: str
    filter: str
    scene: dict[str, Any]  # location, tile, route, hazards
    metrics: dict[str, Any]
    frames: list[dict[str, Any]] = field(default_factory=list)  # per replan: poses and plans, for the GIF
    world: Any = None  # the vad.synth.scenario.ScenePlan driven (for drawing the frames)


def _scene(seed: int, episode: int, tile_size: float):
    from vad.synth.scenario import plan_scene
    from vad.synth.world import LOCATIONS, build_location

    loc = build_location(LOCATIONS[episode % len(LOCATIONS)], seed, tile_size)
    return plan_scene(loc, episode, np.random.default_rng([seed, episode]))


def expert_progress(seed: int, episode: int, tile_size: float, steps: int) -> float:
    """[m] how far the world's own IDM ego gets along its route in `steps` 10 Hz steps (the reference)."""
    plan = _scene(seed, episode, tile_size)
    sim = Simulator(plan.agents, plan.conflicts)
    s0 = float(sim.s[sim.ego])
    for k in range(steps):
        sim.step(k * SIM_DT)
    return float(sim.s[sim.ego]) - s0


def run_episode(
    episode: int,
    seed: int,
    planner: str = "privileged",
    filter_backend: str = "none",
    seconds: float = 15.0,
    tile_size: float = 280.0,
    filter_cfg: Any = None,
    keep_frames: bool = False,
    ckpt: str | None = None,
) -> EpisodeResult:
    if filter_backend not in FILTERS:
        raise ValueError(f"unknown --filter {filter_backend!r}; valid choices: {', '.join(FILTERS)}")
    if planner not in PLANNERS:
        make_planner(planner)  # raises, listing the valid choices
    steps = int(round(seconds / SIM_DT)) if math.isfinite(seconds) else 0
    if steps < 1:
        raise ValueError(f"--seconds {seconds:g}: an episode needs at least {SIM_DT:g} s (one step)")
    flt = None
    if filter_backend != "none":
        import dataclasses

        from safety import FilterConfig, SafetyFilter

        flt = SafetyFilter(dataclasses.replace(filter_cfg or FilterConfig(), backend=filter_backend))
        flt.warm_up()  # loads the compiled code: the latency tally holds plans only
    from vad.sim.traffic import ReactiveTraffic

    reference = expert_progress(seed, episode, tile_size, steps)
    scene = _scene(seed, episode, tile_size)
    plan_fn = make_planner(planner, ckpt, scene, seed * 1000 + episode)
    ego = scene.agents[0]
    x, y, h = ego.path.pose1(ego.s0)
    state = BicycleState(x, y, h, float(ego.v0))
    traffic = ReactiveTraffic(scene.agents, scene.conflicts, state)
    lines, labels = map_lines(scene.tile)
    checker = InfractionChecker(scene.tile)
    tally = FilterTally()
    frames: list[dict[str, Any]] = []
    origin, plan_w, age = np.array([x, y]), None, 0.0
    accel, yaw_rate = 0.0, 0.0
    for k in range(steps):
        if k % REPLAN_EVERY == 0:
            view = scene_view(traffic, lines, labels, accel, yaw_rate)
            raw = plan_fn(traffic, view)
            plan = tally.plan(flt, lambda: filter_input(view, raw, token=f"ep{episode}_t{k}"), raw)  # noqa: B023
            origin = np.array([state.x, state.y])
            plan_w = ego_to_world(plan, state.x, state.y, state.yaw)
            age = 0.0
            if keep_frames:
                frames.append({"t": k * SIM_DT, "poses": traffic.world_poses().copy(),
                               "ego": (state.x, state.y, state.yaw, state.v),
                               "raw": ego_to_world(raw, state.x, state.y, state.yaw), "plan": plan_w})
        a_cmd, steer = control(state, origin, plan_w, DT, age)
        new = step(state, a_cmd, steer, SIM_DT)
        accel = (new.v - state.v) / SIM_DT
        yaw_rate = math.atan2(math.sin(new.yaw - state.yaw), math.cos(new.yaw - state.yaw)) / SIM_DT
        moved = math.hypot(new.x - state.x, new.y - state.y)
        traffic.advance(new)
        state = new
        age += SIM_DT
        checker.check((k + 1) * SIM_DT, traffic, moved)
    log = checker.log
    progress = traffic.progress
    rc = route_completion(progress, reference, log.offroad_distance, log.distance)
    classes = [c["class"] for c in log.collisions]
    ds, penalty = driving_score(rc, classes, len(log.red_lines))
    metrics = {
        "route_completion": rc,
        "progress_m": progress,
        "reference_progress_m": reference,
        "infraction_penalty": penalty,
        "driving_score": ds,
        "collisions": len(log.collisions),
        "collisions_by_class": {c: classes.count(c) for c in sorted(set(classes))},
        "collision_events": log.collisions,
        "offroad_steps": log.offroad_steps,
        "offroad_share": log.offroad_steps / max(log.steps, 1),
        "offroad_distance_m": log.offroad_distance,
        "red_line_infractions": len(log.red_lines),
        **tally.summary(flt is not None),
        "final_speed": state.v,
    }
    info = {"location": scene.location, "tile": scene.tile.kind, "route": scene.route,
            "hazards": [hz.get("type") for hz in scene.hazards], "agents": len(scene.agents) - 1}
    return EpisodeResult(episode, seed, planner, filter_backend, info, metrics, frames, scene)
