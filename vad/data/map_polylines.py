"""Vectorized map ground truth: polylines of the three map classes inside the ego's 60 m x 30 m patch.

Built once per map from the devkit's `NuScenesMap` (geometries in the global frame, indexed by a shapely
STRtree), then queried per keyframe. Conventions follow VAD / MapTR (docs/records_format.md):
- divider (0): `lane_divider` and `road_divider` lines, clipped to the patch;
- ped_crossing (1): outlines of the `ped_crossing` polygons (overlapping ones merged), clipped to the patch,
  closed (first point == last point);
- boundary (2): outlines (exterior and holes) of the union of `road_segment` + `lane` polygons (the
  `drivable_area` polygons where a map has neither), the parts strictly inside the patch (the patch edge
  is not a road boundary).
Each piece is resampled to MAP_POINTS points evenly spaced by arc length, in the t0 ego frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.affinity import affine_transform
from shapely.geometry import LineString, MultiLineString, Polygon, box
from shapely.ops import linemerge, unary_union

from vad.conventions import MAP_POINTS, X_RANGE, Y_RANGE, MapClass
from vad.data.transforms import invert

MIN_PIECE_LENGTH = 0.1  # [m] clipped fragments shorter than this are dropped
SEAM_TOLERANCE = 1e-3  # [m] seams and zero-area slits between adjacent road polygons narrower than 2x this close


@dataclass
class _Layer:
    geoms: list  # shapely geometries in the global frame
    tree: shapely.STRtree | None

    @staticmethod
    def of(geoms: list) -> _Layer:
        geoms = [g for g in geoms if g is not None and not g.is_empty]
        return _Layer(geoms, shapely.STRtree(geoms) if geoms else None)

    def query(self, area: Polygon) -> list:
        if self.tree is None:
            return []
        return [self.geoms[i] for i in self.tree.query(area, predicate="intersects")]


class MapIndex:
    """The three map classes of one `NuScenesMap`, indexed for patch queries."""

    def __init__(self, nusc_map):
        lines = [r["line_token"] for r in nusc_map.lane_divider + nusc_map.road_divider]
        self.dividers = _Layer.of([nusc_map.extract_line(t) for t in lines])
        self.crossings = _Layer.of([_valid(nusc_map.extract_polygon(r["polygon_token"])) for r in nusc_map.ped_crossing])
        road = [r["polygon_token"] for r in nusc_map.road_segment + nusc_map.lane]
        if not road:
            road = [t for r in nusc_map.drivable_area for t in r["polygon_tokens"]]
        self.road = _Layer.of([_valid(nusc_map.extract_polygon(t)) for t in road])

    def polylines(self, ego_to_global: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, MAP_POINTS, 2) [m] polylines in the ego frame of `ego_to_global` (4, 4) and (M,) labels."""
        global_to_ego = invert(ego_to_global)
        patch = box(X_RANGE[0], Y_RANGE[0], X_RANGE[1], Y_RANGE[1])
        area = _transform(patch, ego_to_global)  # the patch in the global frame
        to_ego = lambda geoms: [_transform(g, global_to_ego) for g in geoms]  # noqa: E731

        out: list[tuple[np.ndarray, int]] = []
        for g in to_ego(self.dividers.query(area)):
            out += [(p, MapClass.DIVIDER) for p in _pieces(g.intersection(patch))]
        crossings = unary_union(to_ego(self.crossings.query(area))).intersection(patch)
        for poly in _polygons(crossings):
            out += [(p, MapClass.PED_CROSSING) for p in _pieces(poly.exterior)]
        road = _close_seams(unary_union(to_ego(self.road.query(area))))
        inner = box(X_RANGE[0] + 1e-6, Y_RANGE[0] + 1e-6, X_RANGE[1] - 1e-6, Y_RANGE[1] - 1e-6)
        for poly in _polygons(road):
            for ring in [poly.exterior, *poly.interiors]:
                out += [(p, MapClass.BOUNDARY) for p in _pieces(linemerge_ring(ring.intersection(inner)))]
        if not out:
            return np.zeros((0, MAP_POINTS, 2)), np.zeros((0,), dtype=np.int64)
        return np.stack([p for p, _ in out]), np.array([int(c) for _, c in out], dtype=np.int64)


def resample(line: LineString, n: int = MAP_POINTS) -> np.ndarray:
    """(n, 2) points evenly spaced by arc length along `line`, both ends included."""
    d = np.linspace(0.0, line.length, n)
    return shapely.get_coordinates(shapely.line_interpolate_point(line, d))[:, :2]


def linemerge_ring(g):
    """Join the pieces of a clipped ring that were split only at the ring's start point."""
    if isinstance(g, MultiLineString):
        return linemerge(g)
    return g


def _pieces(g) -> list[np.ndarray]:
    """Every line of `g` (LineString / LinearRing / Multi* / collection) longer than MIN_PIECE_LENGTH."""
    lines = [LineString(c) for c in _line_coords(g)]
    return [resample(line) for line in lines if line.length >= MIN_PIECE_LENGTH]


def _line_coords(g) -> list[np.ndarray]:
    if g.is_empty:
        return []
    if g.geom_type in ("LineString", "LinearRing"):
        return [np.asarray(g.coords)[:, :2]]
    if hasattr(g, "geoms"):
        return [c for part in g.geoms for c in _line_coords(part)]
    return []  # points from a tangential touch


def _polygons(g) -> list[Polygon]:
    if g.is_empty:
        return []
    if g.geom_type == "Polygon":
        return [g]
    if hasattr(g, "geoms"):
        return [p for part in g.geoms for p in _polygons(part)]
    return []


def _close_seams(g):
    """Morphological closing by SEAM_TOLERANCE: the union of polygons that share edges can keep zero-area
    holes and slits along the shared edges (floating-point seams); they are not road boundaries."""
    if g.is_empty:
        return g
    grown = g.buffer(SEAM_TOLERANCE, join_style="mitre")
    return grown.buffer(-SEAM_TOLERANCE, join_style="mitre")


def _valid(poly):
    return poly if poly.is_valid else shapely.make_valid(poly)


def _transform(g, m: np.ndarray):
    """Apply the xy part of a (4, 4) rigid transform to a shapely geometry."""
    return affine_transform(g, [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 3], m[1, 3]])
