"""The independent verifier: margins by hand, sub-step (anti-tunnelling) checks, kinematics, the t0 rule."""

import math

import numpy as np
import pytest

from safety import EgoState, FilterConfig, FilterInput
from safety.check import barrier_bound, trajectory_collisions, verify
from safety.input import BOUNDARY, DIVIDER
from safety.kinematics import kinematic_violations
from safety.scenarios import scene, straight_plan

CFG = FilterConfig()


def test_margins_by_hand():
    """Stationary ego, a car 20 m ahead, a boundary 3 m to the right, a divider along the lane 2 m left."""
    plan = np.zeros((6, 2))
    road = [(BOUNDARY, np.array([[-10.0, -3.0], [40.0, -3.0]])), (DIVIDER, np.array([[-10.0, 2.0], [40.0, 2.0]]))]
    inp = scene(plan, 0.0, [([20.0, 0.0, 4.5, 1.9, 0.0], None)], road)
    v = verify(inp, plan, CFG)
    front = 1.3 + 4.084 / 2 + 3.0  # inflated footprint front [m]
    assert v.margins.agent == pytest.approx(20.0 - 2.25 - front, abs=1e-6)
    assert v.margins.collision == pytest.approx(20.0 - 2.25 - 1.3 - 4.084 / 2, abs=1e-6)
    assert v.margins.boundary == pytest.approx(3.0 - 1.85 / 2 - 1.0, abs=1e-6)
    assert v.margins.direction == pytest.approx(CFG.max_heading_error, abs=1e-6)  # parallel, within 2 m
    assert v.ok


def test_direction_margin_of_a_crossing_heading():
    ang = np.radians(50.0)
    plan = np.stack([np.arange(1, 7) * np.cos(ang), np.arange(1, 7) * np.sin(ang)], 1)
    inp = scene(plan, 2.0, [], [(DIVIDER, np.array([[40.0, 1.0], [-10.0, 1.0]]))])
    v = verify(inp, plan, CFG)
    assert v.margins.direction == pytest.approx(CFG.max_heading_error - ang, abs=1e-6)
    assert not v.ok and any(f.startswith("direction") for f in v.failures)


def test_sub_steps_catch_tunnelling():
    """20 m/s past a thin static box between two waypoints: only the sub-steps see it."""
    plan = straight_plan(20.0)
    boxes = np.array([[[15.0, 0.0]] * 7])  # (1, T+1, 2) static, t0 included
    yaws = np.zeros((1, 7))
    sizes = np.array([[0.3, 3.0]])
    hit_fine = trajectory_collisions(plan, boxes, yaws, sizes, substeps=4)
    hit_coarse = trajectory_collisions(plan, boxes, yaws, sizes, substeps=1)
    assert hit_fine.any() and not hit_coarse.any()


def test_trajectory_collisions_is_heading_aware():
    """A box beside the ego's path: a straight pass clears it, the same positions turned 45 degrees do not."""
    plan = np.stack([np.arange(1, 7) * 2.0, np.zeros(6)], 1)
    boxes = np.array([[[6.0, 2.2]] * 7])
    yaws, sizes = np.zeros((1, 7)), np.array([[4.0, 1.8]])
    straight = np.column_stack([plan, np.zeros(6)])
    turned = np.column_stack([plan, np.full(6, np.pi / 4)])
    assert not trajectory_collisions(straight, boxes, yaws, sizes).any()
    assert trajectory_collisions(turned, boxes, yaws, sizes).any()
    valid = np.zeros((1, 7), bool)
    assert not trajectory_collisions(turned, boxes, yaws, sizes, valid).any()


def test_kinematic_limits():
    t = 0.5 * np.arange(1, 7)
    hard_accel = np.stack([5.0 * t + 2.0 * t**2, 0 * t], 1)  # 4 m/s^2
    assert any(k.startswith("accel") for k in kinematic_violations(hard_accel, 0.5, 5.0, 4.0, CFG, 1e-3))
    back = np.stack([-1.0 * t, 0 * t], 1)
    assert "reversing" in kinematic_violations(back, 0.5, 0.0, 0.0, CFG, 1e-3)
    assert kinematic_violations(straight_plan(8.0), 0.5, 8.0, 0.0, CFG, 1e-3) == []
    too_fast = straight_plan(25.0)
    assert any(k.startswith("speed") for k in kinematic_violations(too_fast, 0.5, 25.0, 0.0, CFG, 1e-3))


def test_barrier_bound():
    assert barrier_bound(np.array(0.5), np.arange(3), CFG).tolist() == [0.0, 0.0, 0.0]
    assert barrier_bound(np.array(-1.0), np.arange(3), CFG).tolist() == [-1.0, -1.0, -1.0]
    cfg = FilterConfig(barrier_rate=0.5)
    assert barrier_bound(np.array(-1.0), np.arange(3), cfg).tolist() == [-1.0, -0.5, -0.25]
    strict = FilterConfig(t0_relaxation=False)
    assert barrier_bound(np.array(-1.0), np.arange(3), strict).tolist() == [0.0, 0.0, 0.0]


def test_t0_rule_on_a_queue():
    """Stopped 2 m behind a stopped car: short of the 3 m at t0; standing still passes, creeping closer not."""
    inp = scene(np.zeros((6, 2)), 0.0, [([8.0, 0.0, 4.5, 1.9, 0.0], None)], [])
    v = verify(inp, inp.plan, CFG)
    assert v.t0.agent < 0 and v.ok
    creep = np.stack([np.linspace(0.1, 0.6, 6), np.zeros(6)], 1)
    v = verify(inp, creep, CFG)
    assert not v.ok and any(f.startswith("agent") for f in v.failures)


def test_switched_off_constraints_are_reported_not_enforced():
    inp = scene(straight_plan(8.0), 8.0, [([12.0, 0.0, 4.5, 1.9, 0.0], None)], [])
    cfg = FilterConfig(agents=False)
    v = verify(inp, inp.plan, cfg)
    assert v.ok and v.margins.collision < 0


def test_no_scene_margins_are_infinite():
    inp = FilterInput(plan=straight_plan(5.0), ego=EgoState(speed=5.0))
    v = verify(inp, inp.plan, CFG)
    assert v.ok and all(math.isinf(getattr(v.margins, k)) for k in ("agent", "boundary", "direction"))


def test_repeated_polyline_points_do_not_turn_margins_nan():
    line = np.array([[-10.0, -3.0], [10.0, -3.0], [40.0, -3.0]])
    plan = straight_plan(5.0)
    clean = verify(scene(plan, 5.0, [], [(BOUNDARY, line)]), plan, CFG)
    doubled = verify(scene(plan, 5.0, [], [(BOUNDARY, np.repeat(line, 2, axis=0))]), plan, CFG)
    assert math.isfinite(doubled.margins.boundary)
    assert doubled.margins.boundary == pytest.approx(clean.margins.boundary, abs=1e-9)
    stopped = verify(scene(np.zeros((6, 2)), 0.0, [], [(BOUNDARY, line)]), np.zeros((6, 2)), CFG)
    assert stopped.ok and math.isfinite(stopped.margins.boundary)


def test_the_compiled_footprints_are_box_corners_at_the_centres():
    """safety.poses.footprints (the verifier's footprints, compiled) is box_corners at the box centres
    rear_axle_to_center ahead of the rear axle, bit for bit, with the corners' joint bounding box."""
    from safety.poses import box_corners, footprints

    rng = np.random.default_rng(5)
    for _ in range(50):
        P = int(rng.integers(1, 30))
        pos, yaw = rng.normal(0.0, 20.0, (P, 2)), rng.uniform(-4.0, 4.0, P)
        r, length, width = rng.uniform(0.5, 2.0), rng.uniform(3.0, 12.0), rng.uniform(1.5, 6.0)
        centers, corners, bbox = footprints(pos, yaw, r, length, width)
        ref_c = pos + r * np.stack([np.cos(yaw), np.sin(yaw)], -1)
        ref = box_corners(ref_c, yaw, length, width)
        assert np.array_equal(centers, ref_c) and np.array_equal(corners, ref)
        flat = ref.reshape(-1, 2)
        assert np.array_equal(bbox, np.concatenate([flat.min(0), flat.max(0)]))


def test_t0_margins_are_the_reference_libraries_values():
    """The t0 clearances (compiled; fcl / shapely confirm only those that can set a barrier bound) equal
    python-fcl's and shapely's own t0 distances, short ones and clear ones alike."""
    import dataclasses

    import fcl
    import shapely

    from safety.random_scene import random_scene
    from safety.tracks import agent_tracks

    def fcl_distance(a_box, b_box):
        objs = []
        for x, y, length, width, yaw in (a_box, b_box):
            o = fcl.CollisionObject(fcl.Box(length, width, 100.0))
            o.setQuatRotation(np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]))
            o.setTranslation(np.array([x, y, 0.0]))
            objs.append(o)
        res = fcl.CollisionResult()
        if fcl.collide(*objs, fcl.CollisionRequest(num_max_contacts=8, enable_contact=True), res):
            return -max(c.penetration_depth for c in res.contacts)
        return max(fcl.distance(*objs, fcl.DistanceRequest(), fcl.DistanceResult()), 0.0)  # -1 = touching

    rng = np.random.default_rng(9)
    short = 0
    for i in range(40):
        inp = random_scene(rng, 6, 9)
        if i % 2:  # an agent and a boundary close to the ego at t0 (a queue, a kerb)
            boxes = np.asarray(inp.agent_boxes).copy()
            boxes[0, :2] = rng.uniform([6.0, -1.0], [9.0, 1.0])
            pts = list(inp.map_points)
            pts[0] = np.stack([np.linspace(-20.0, 60.0, 20), np.full(20, -rng.uniform(1.2, 2.2))], 1)
            inp = dataclasses.replace(inp, agent_boxes=boxes, map_points=tuple(pts),
                                      agent_scores=np.maximum(inp.agent_scores, 0.6),
                                      map_scores=np.maximum(inp.map_scores, 0.6))
        v = verify(inp, inp.plan, CFG)
        e, tr = inp.ego, agent_tracks(inp, CFG)
        ego = (e.rear_axle_to_center, 0.0, e.length + 2 * CFG.agent_front_margin,
               e.width + 2 * CFG.agent_side_margin, 0.0)
        agent = min((fcl_distance(ego, (*tr.centers[a, 0], *tr.sizes[a], tr.yaws[a, 0])) for a in range(len(tr))),
                    default=math.inf)
        footprint = shapely.box(e.rear_axle_to_center - e.length / 2, -e.width / 2,
                                e.rear_axle_to_center + e.length / 2, e.width / 2)
        lines = [shapely.LineString(p) for p, lab, s in zip(inp.map_points, inp.map_labels, inp.map_scores, strict=True)
                 if lab == BOUNDARY and s >= CFG.map_score_threshold]
        boundary = min((footprint.distance(g) for g in lines), default=math.inf) - CFG.boundary_margin
        assert v.t0.agent == pytest.approx(agent, abs=1e-9)
        assert v.t0.boundary == pytest.approx(boundary, abs=1e-9)
        short += v.t0.agent < 0 or v.t0.boundary < 0
    assert short >= 10  # the short case (where the reference libraries decide) is exercised
