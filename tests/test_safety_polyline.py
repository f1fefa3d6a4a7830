"""The verifier's compiled map geometry (safety.polyline_distance) against shapely, its reference."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from safety.check import _line, _polyline_geometry
from safety.polyline_distance import box_polyline_distance, local_direction, make_polylines, path_crossings
from safety.poses import box_corners


def _random_lines(rng, count: int) -> list[np.ndarray]:
    lines = []
    for _ in range(count):
        p = np.cumsum(rng.normal(0.0, 2.0, (int(rng.integers(2, 8)), 2)), 0) + rng.uniform(-5, 5, 2)
        if len(p) > 2 and rng.random() < 0.2:
            p[1] = p[0]  # a repeated point (dropped, as GEOS needs)
        if np.linalg.norm(np.diff(p, axis=0), axis=1).max() < 1e-6:
            p[-1] += 1.0  # validated input has no zero-length polyline
        lines.append(p)
    return lines


def _scene(rng):
    """Random polylines, their segment arrays and their shapely lines."""
    lines = _random_lines(rng, int(rng.integers(1, 6)))
    return lines, make_polylines(lines), np.array([_line(p) for p in lines], dtype=object)


def test_make_polylines_keeps_each_line_its_segments_arc_lengths_and_bounds():
    rng = np.random.default_rng(1)
    for _ in range(100):
        lines = [rng.normal(0.0, 2.0, (int(rng.integers(1, 6)), 2)) for _ in range(int(rng.integers(1, 6)))]
        for p in lines:
            if len(p) > 2 and rng.random() < 0.3:
                p[1] = p[0]
            if rng.random() < 0.1:
                p[:] = p[0]  # a lone point: one zero-length segment
        poly = make_polylines(lines)
        assert len(poly) == len(lines)
        for i, p in enumerate(lines):
            q = p[np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])]
            q = np.vstack([q, q]) if len(q) == 1 else q
            mine = poly.line == i
            seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
            assert poly.first[i] == np.nonzero(mine)[0][0]
            np.testing.assert_allclose(poly.a[mine], q[:-1])
            np.testing.assert_allclose(poly.b[mine], q[1:])
            np.testing.assert_allclose(poly.s0[mine], np.concatenate([[0.0], np.cumsum(seg)[:-1]]), atol=1e-12)
            assert abs(poly.length[i] - seg.sum()) < 1e-12
            np.testing.assert_allclose(poly.bounds[i], np.concatenate([q.min(0), q.max(0)]))


def test_the_shapely_geometry_from_the_segments_is_the_one_from_the_points():
    """The verifier builds a polyline's shapely line from the segments make_polylines kept; it must be the
    very geometry `_line` builds from the raw points (repeats, near-repeats below 1e-9 m, lone points)."""
    rng = np.random.default_rng(3)
    lone = 0
    for _ in range(300):
        lines = []
        for _ in range(int(rng.integers(1, 5))):
            p = rng.normal(0.0, 5.0, (int(rng.integers(1, 9)), 2))
            for k in range(1, len(p)):
                u = rng.random()
                if u < 0.25:
                    p[k] = p[k - 1]
                elif u < 0.35:
                    p[k] = p[k - 1] + rng.normal(0.0, 1e-10, 2)
            lines.append(p)
        poly = make_polylines(lines)
        for i, p in enumerate(lines):
            mine, ref = _polyline_geometry(poly, i), _line(p)
            lone += ref.geom_type == "Point"
            assert shapely.to_wkb(mine) == shapely.to_wkb(ref)
    assert lone > 20  # the lone-point case was exercised


def test_make_polylines_names_an_empty_polyline():
    with pytest.raises(ValueError, match="polyline 1 has no points"):
        make_polylines([np.zeros((2, 2)), np.zeros((0, 2))])


def test_box_polyline_distance_nearest_point_and_direction_are_shapelys():
    rng = np.random.default_rng(0)
    checked_direction = 0
    for _ in range(150):
        lines, poly, geoms = _scene(rng)
        P = 10
        centers, yaws = rng.uniform(-5, 5, (P, 2)), rng.uniform(-3, 3, P)
        dist, seg, point = box_polyline_distance(poly, centers, yaws, 2.0, 0.9)
        polys = shapely.polygons(box_corners(centers, yaws, np.full(P, 4.0), np.full(P, 1.8)))
        np.testing.assert_allclose(dist, shapely.distance(geoms[:, None], polys[None]), atol=1e-12)
        # the nearest point lies on the polyline at that distance (inside or on the box where they meet)
        on_line = shapely.distance(shapely.points(point.reshape(-1, 2)), np.repeat(geoms, P))
        at = shapely.distance(shapely.points(point.reshape(-1, 2)), np.tile(polys, len(lines)))
        np.testing.assert_allclose(on_line, 0.0, atol=1e-9)
        np.testing.assert_allclose(at, dist.reshape(-1), atol=1e-9)
        # away from the box the nearest point is unique: shapely's chord direction there
        li, pi = np.nonzero(dist > 1e-6)
        if len(li):
            mine = local_direction(poly, li, seg[li, pi], point[li, pi])
            near = shapely.get_point(shapely.shortest_line(geoms[li], polys[pi]), 0)
            s = shapely.line_locate_point(geoms[li], near)
            length = shapely.length(geoms[li])
            a = shapely.get_coordinates(shapely.line_interpolate_point(geoms[li], np.clip(s - 0.05, 0, length)))
            b = shapely.get_coordinates(shapely.line_interpolate_point(geoms[li], np.clip(s + 0.05, 0, length)))
            ref = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
            np.testing.assert_allclose(np.angle(np.exp(1j * (mine - ref))), 0.0, atol=1e-9)
            checked_direction += len(li)
        # a subset of the lines, in the order asked for
        some = np.array([len(lines) - 1, 0])
        np.testing.assert_array_equal(box_polyline_distance(poly, centers, yaws, 2.0, 0.9, lines=some)[0], dist[some])
    assert checked_direction > 1000


def test_path_crossings_are_shapelys_and_touches_are_left_to_it():
    rng = np.random.default_rng(3)
    met = 0
    for _ in range(300):
        _, poly, geoms = _scene(rng)
        path = np.vstack([[0.0, 0.0], np.cumsum(rng.normal(0, 2, (6, 2)), 0)])
        meets, undecided = path_crossings(poly, path)
        ref = shapely.intersects(geoms, shapely.LineString(path))
        np.testing.assert_array_equal(meets[~undecided], ref[~undecided])
        met += int(meets.sum())
    assert met > 50
    # a boundary that the path only touches at a vertex is undecided (shapely then decides)
    poly = make_polylines([np.array([[2.0, -1.0], [2.0, 0.0], [3.0, -1.0]])])
    meets, undecided = path_crossings(poly, np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]))
    assert not meets[0] and undecided[0]
