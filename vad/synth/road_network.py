"""The road network of one map tile: roads, lanes, junction connectors, crossings, walkways, boundaries.

A tile is one of `TILE_KINDS`: a four-way intersection ("cross"), a T-junction ("tee"), a long curvy two-way
road ("curve"), or a narrow curvy one ("narrow"). Traffic keeps to the right. Every lane is an exact parallel
of its road's centreline (`vad.synth.curve`); junction connectors are straight-arc-straight corners. The map
writer turns a tile into devkit map records; the simulator routes agents along its lanes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vad.synth.curve import Curve, Piece, corner, wrap_angle

TILE_KINDS = ("cross", "tee", "curve", "narrow")
CROSSING_WIDTH = 4.0  # [m] along the road
CROSSING_GAP = 1.0  # [m] between the junction edge and the crossing
WALKWAY_WIDTH = 3.0  # [m]


@dataclass
class Road:
    id: str
    centre: Curve  # arms point away from the junction; "forward" lanes travel along it
    lanes: int  # per direction
    lane_width: float  # [m]
    is_arm: bool  # an arm of a junction (forward = outgoing, backward = incoming)

    @property
    def half_width(self) -> float:
        return self.lanes * self.lane_width

    def strip(self, d_left: float, d_right: float, step: float = 0.01) -> np.ndarray:
        """Polygon (N, 2) between the offsets d_left > d_right [m] along the whole road."""
        a = self.centre.offset(d_left).polyline(step)
        b = self.centre.offset(d_right).polyline(step)
        return np.concatenate([b, a[::-1]])


@dataclass
class Lane:
    id: str
    curve: Curve  # centreline in the travel direction
    width: float  # [m]
    road: str  # road id ("" for a connector)
    connector: bool = False
    left_edge: Curve | None = None  # in the travel direction; None for connectors
    right_edge: Curve | None = None
    left_type: str = "NIL"  # devkit lane-divider segment type of the left edge
    right_type: str = "NIL"
    successors: list[str] = field(default_factory=list)
    predecessors: list[str] = field(default_factory=list)
    turn: str = "straight"  # for connectors: "left", "right", "straight"

    def polygon(self) -> np.ndarray:
        a = self.curve.offset(self.width / 2).polyline()
        b = self.curve.offset(-self.width / 2).polyline()
        return np.concatenate([b, a[::-1]])


@dataclass
class Tile:
    kind: str
    centre: tuple[float, float]  # [m] world
    roads: dict[str, Road]
    lanes: dict[str, Lane]
    junction: np.ndarray | None  # (N, 2) polygon of the intersection area
    crossings: list[tuple[np.ndarray, str, float]]  # (polygon (4, 2), road id, s of its middle [m])
    walkways: list[np.ndarray]  # polygons
    road_dividers: list[tuple[np.ndarray, str]]  # (polyline, road id)
    lane_dividers: list[tuple[np.ndarray, str]]  # (polyline, road id)
    edges: list[np.ndarray]  # road-edge polylines (painted solid white)

    def drivable(self):
        """The drivable area as one shapely geometry (union of road strips and the junction)."""
        from shapely.geometry import Polygon
        from shapely.ops import unary_union

        parts = [Polygon(r.strip(r.half_width, -r.half_width)) for r in self.roads.values()]
        if self.junction is not None:
            parts.append(Polygon(self.junction))
        return unary_union(parts).buffer(0)


def _arm_curve(start: tuple[float, float, float], length: float, rng: np.random.Generator, curvy: bool) -> Curve:
    first = float(rng.uniform(20.0, 35.0))
    if not curvy or length - first < 40.0:
        return Curve(start, (Piece("S", length),))
    radius = float(rng.uniform(60.0, 120.0))
    angle = float(rng.uniform(0.15, 0.45))
    arc = min(radius * angle, length - first - 10.0)
    kind = "L" if rng.random() < 0.5 else "R"
    return Curve(start, (Piece("S", first), Piece(kind, arc, radius), Piece("S", length - first - arc)))


def _through_curve(centre, heading, half_len, rng, radii, max_angle) -> Curve:
    """A road through the tile centre: a curvy half each way, joined at the centre."""

    def half(h0: float) -> Curve:
        pieces, left = [], half_len
        while left > 1.0:
            straight = min(float(rng.uniform(10.0, 40.0)), left)
            pieces.append(Piece("S", straight))
            left -= straight
            if left <= 1.0:
                break
            r = float(rng.uniform(*radii))
            arc = min(r * float(rng.uniform(0.3, max_angle)), left)
            pieces.append(Piece("L" if rng.random() < 0.5 else "R", arc, r))
            left -= arc
        return Curve((centre[0], centre[1], h0), tuple(pieces))

    fwd = half(heading)
    back = half(float(wrap_angle(heading + math.pi))).reversed()
    return back.then(fwd)


def _fits(curve: Curve, half_width: float, centre: tuple[float, float], half_size: float) -> bool:
    from shapely.geometry import LineString

    for d in (half_width, -half_width):
        pts = curve.offset(d).polyline(0.05)
        if np.abs(pts - np.asarray(centre)).max() > half_size or not LineString(pts).is_simple:
            return False
    return True


def _add_road_lanes(tile_lanes: dict[str, Lane], road: Road) -> None:
    c, n, w = road.centre, road.lanes, road.lane_width
    for k in range(n):
        inner = "DOUBLE_SOLID_YELLOW" if k == 0 else "SINGLE_DASHED_WHITE"
        outer = "SINGLE_SOLID_WHITE" if k == n - 1 else "SINGLE_DASHED_WHITE"
        fid = f"{road.id}/{'out' if road.is_arm else 'fwd'}{k}"
        tile_lanes[fid] = Lane(
            fid, c.offset(-(k + 0.5) * w), w, road.id,
            left_edge=c.offset(-k * w), right_edge=c.offset(-(k + 1) * w), left_type=inner, right_type=outer,
        )
        bid = f"{road.id}/{'in' if road.is_arm else 'bwd'}{k}"
        tile_lanes[bid] = Lane(
            bid, c.offset((k + 0.5) * w).reversed(), w, road.id,
            left_edge=c.offset(k * w).reversed(), right_edge=c.offset((k + 1) * w).reversed(),
            left_type=inner, right_type=outer,
        )


def _road_lines(tile: Tile, road: Road) -> None:
    c, n, w = road.centre, road.lanes, road.lane_width
    tile.road_dividers.append((c.polyline(), road.id))
    for k in range(1, n):
        tile.lane_dividers.append((c.offset(k * w).polyline(), road.id))
        tile.lane_dividers.append((c.offset(-k * w).polyline(), road.id))
    tile.edges.append(c.offset(n * w - 0.3).polyline())
    tile.edges.append(c.offset(-(n * w - 0.3)).polyline())
    tile.walkways.append(road.strip(n * w + WALKWAY_WIDTH, n * w))
    tile.walkways.append(road.strip(-n * w, -(n * w + WALKWAY_WIDTH)))


def build_tile(kind: str, centre: tuple[float, float], size: float, rng: np.random.Generator) -> Tile:
    """A tile of `kind` (one of TILE_KINDS) centred at `centre` [m], fitting a size x size [m] square."""
    if kind not in TILE_KINDS:
        raise ValueError(f"unknown tile kind {kind!r}: expected one of {TILE_KINDS}")
    cx, cy = centre
    rot = float(rng.uniform(-math.pi, math.pi))
    tile = Tile(kind, centre, {}, {}, None, [], [], [], [], [])
    if kind in ("curve", "narrow"):
        narrow = kind == "narrow"
        lanes = 1 if narrow else int(rng.integers(1, 3))
        width = float(rng.uniform(2.6, 2.85)) if narrow else float(rng.uniform(3.2, 3.7))
        radii = (25.0, 50.0) if not narrow else (40.0, 80.0)
        half = size / 2 - 12.0
        for _ in range(50):  # redraw until the road neither crosses itself nor leaves the tile
            curve = _through_curve((cx, cy), rot, half * 0.9, rng, radii, 1.0)
            if _fits(curve, lanes * width + WALKWAY_WIDTH + 1.0, (cx, cy), size / 2 - 2.0):
                break
        else:
            raise RuntimeError(f"could not lay out a {kind} tile at {centre}")
        road = Road("r0", curve, lanes, width, False)
        tile.roads[road.id] = road
        _add_road_lanes(tile.lanes, road)
        _road_lines(tile, road)
        return tile

    # junction tiles: road A along arms 0/2, road B along arms 1/3 (a "tee" has no arm 1)
    n_a, w_a = int(rng.integers(2, 4)), float(rng.uniform(3.2, 3.6))
    n_b, w_b = int(rng.integers(1, 3)), float(rng.uniform(3.2, 3.6))
    r0 = max(n_a * w_a, n_b * w_b) + 6.0
    arm_ids = (0, 2, 3) if kind == "tee" else (0, 1, 2, 3)
    arm_len = size / 2 - 10.0 - r0
    for k in arm_ids:
        h = rot + k * math.pi / 2
        start = (cx + r0 * math.cos(h), cy + r0 * math.sin(h), float(wrap_angle(h)))
        n, w = (n_a, w_a) if k in (0, 2) else (n_b, w_b)
        road = Road(f"a{k}", _arm_curve(start, arm_len, rng, curvy=rng.random() < 0.6), n, w, True)
        tile.roads[road.id] = road
        _add_road_lanes(tile.lanes, road)
        _road_lines(tile, road)
        if rng.random() < 0.75:
            s0, s1 = CROSSING_GAP, CROSSING_GAP + CROSSING_WIDTH
            # the first piece of an arm is straight and longer than the crossing
            x, y, hh = road.centre.start
            u, nrm = np.array([math.cos(hh), math.sin(hh)]), np.array([-math.sin(hh), math.cos(hh)])
            o = np.array([x, y])
            hw = road.half_width
            poly = np.stack([o + s0 * u - hw * nrm, o + s1 * u - hw * nrm, o + s1 * u + hw * nrm, o + s0 * u + hw * nrm])
            tile.crossings.append((poly, road.id, (s0 + s1) / 2))

    # connectors: incoming lanes of each arm to the outgoing lanes of the others
    def rel(a: int, b: int) -> str:
        d = (b - a) % 4
        return {2: "straight", 3: "left", 1: "right"}[d]  # arm b seen from a car arriving on arm a

    for a in arm_ids:
        ra = tile.roads[f"a{a}"]
        for b in arm_ids:
            if b == a:
                continue
            rb = tile.roads[f"a{b}"]
            turn = rel(a, b)
            if turn == "straight":
                pairs = [(k, k) for k in range(min(ra.lanes, rb.lanes))]
            elif turn == "left":
                pairs = [(0, 0)]
            else:
                pairs = [(ra.lanes - 1, rb.lanes - 1)]
            for i, j in pairs:
                src, dst = tile.lanes[f"a{a}/in{i}"], tile.lanes[f"a{b}/out{j}"]
                cid = f"j/a{a}in{i}-a{b}out{j}"
                tile.lanes[cid] = Lane(cid, corner(src.curve.end, dst.curve.start), src.width, "", True, turn=turn)
                src.successors.append(cid)
                tile.lanes[cid].predecessors.append(src.id)
                tile.lanes[cid].successors.append(dst.id)
                dst.predecessors.append(cid)

    from shapely.geometry import MultiPoint, Polygon

    pts = []
    for k in arm_ids:  # the junction reaches 0.3 m into each arm: the union has no seams along the joints
        r = tile.roads[f"a{k}"]
        x, y, h = r.centre.start
        nrm, u = np.array([-math.sin(h), math.cos(h)]), np.array([math.cos(h), math.sin(h)])
        for along in (0.0, 0.3):
            o = np.array([x, y]) + along * u
            pts += [o + r.half_width * nrm, o - r.half_width * nrm]
    for lane in tile.lanes.values():
        if lane.connector:
            pts += list(Polygon(lane.polygon()).exterior.coords)
    hull = MultiPoint([tuple(p) for p in pts]).convex_hull
    tile.junction = np.asarray(hull.exterior.coords)[:-1]
    return tile
