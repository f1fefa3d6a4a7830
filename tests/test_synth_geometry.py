"""Geometry of the synthetic world: exact lane offsets, junction corners, arclines the devkit reads back."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vad.synth.curve import Curve, Piece, corner, wrap_angle
from vad.synth.path import Path
from vad.synth.road_network import TILE_KINDS, build_tile


def _curve() -> Curve:
    return Curve((10.0, -5.0, 0.3), (Piece("S", 20.0), Piece("L", 30.0, 40.0), Piece("R", 15.0, 25.0)))


@pytest.mark.parametrize("d", [-3.5, 1.75, 5.0])
def test_offset_curve_is_parallel(d):
    base, off = _curve(), _curve().offset(d)
    pts, _ = off.sample(0.5)
    ref, _ = base.sample(0.05)
    dist = np.linalg.norm(pts[:, None, :2] - ref[None, :, :2], axis=-1).min(axis=1)
    assert np.allclose(dist, abs(d), atol=2e-3)
    # the offset point lies to the left for d > 0
    x, y, h = base.start
    assert np.allclose(off.start[:2], (x - d * math.sin(h), y + d * math.cos(h)))


def test_reversed_curve_retraces():
    c = _curve()
    a, _ = c.sample(0.5)
    b, _ = c.reversed().sample(0.5)
    assert np.allclose(a[::-1, :2], b[:, :2], atol=1e-9)
    assert np.allclose(wrap_angle(b[:, 2] - a[::-1, 2] - math.pi), 0.0, atol=1e-9)


def test_corner_joins_the_poses():
    a, b = (0.0, 0.0, 0.0), (12.0, 9.0, math.pi / 2)
    c = corner(a, b)
    assert np.allclose(c.end[:2], b[:2], atol=1e-9)
    assert abs(wrap_angle(c.end[2] - b[2])) < 1e-9
    assert [p.kind for p in c.pieces] == ["S", "L"]  # 3 m straight, then a 9 m radius quarter turn
    assert c.pieces[1].radius == pytest.approx(9.0)


def test_devkit_discretizes_our_arclines_onto_the_curve():
    from nuscenes.map_expansion.arcline_path_utils import discretize_lane, length_of_lane

    c = _curve()
    lane = c.arclines()
    assert length_of_lane(lane) == pytest.approx(c.length)
    poses = np.array(discretize_lane(lane, 0.5))
    ref, _ = c.sample(0.02)
    dist = np.linalg.norm(poses[:, None, :2] - ref[None, :, :2], axis=-1).min(axis=1)
    assert dist.max() < 0.01


def test_path_pose_and_projection():
    p = Path.from_curves([_curve()], ["x"])
    s = np.array([3.0, 25.0, 60.0])
    q = p.pose(s, 1.5)
    ps, lat, _ = p.project(q[:, :2], 0.0, p.length)
    assert np.allclose(ps, s, atol=0.02)
    assert np.allclose(lat, 1.5, atol=0.01)


@pytest.mark.parametrize("kind", TILE_KINDS)
def test_tiles_are_connected_and_on_the_drivable_area(kind):
    from shapely.geometry import Point

    tile = build_tile(kind, (300.0, 300.0), 280.0, np.random.default_rng(3))
    road = tile.drivable().buffer(0.05)
    for lane in tile.lanes.values():
        pts, _ = lane.curve.sample(1.0)
        assert all(road.contains(Point(x, y)) for x, y, _ in pts), lane.id
        for nxt in lane.successors:  # successors start where the lane ends, heading on
            n = tile.lanes[nxt].curve.start
            assert np.allclose(n[:2], lane.curve.end[:2], atol=1e-6)
            assert abs(wrap_angle(n[2] - lane.curve.end[2])) < 1e-6
    turns = {lane.turn for lane in tile.lanes.values() if lane.connector}
    assert turns == ({"left", "right", "straight"} if kind in ("cross", "tee") else set())
    with pytest.raises(ValueError, match="expected one of"):
        build_tile("roundabout", (0.0, 0.0), 280.0, np.random.default_rng(0))
