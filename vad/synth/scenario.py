"""Plan one scene: pick a tile and an ego route, place the hazard of the scene, fill in background traffic.

The hazard and the route turn of scene i follow fixed cycles (`scene_spec`), so every hazard type and every
command occur in any dataset of a handful of scenes; everything else is drawn from the scene's random stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vad.conventions import EGO_LENGTH, EGO_WIDTH
from vad.synth.agents import CATEGORY_SIZES, Agent, Brake, LaneChange
from vad.synth.path import Path
from vad.synth.road_network import CROSSING_WIDTH, WALKWAY_WIDTH, Lane, Tile
from vad.synth.world import LocationMap, connector_conflicts

HAZARDS = ("cut_in", "lead_brake", "ped_step_out", "stopped_vehicle", "narrow_road")
ROUTE_TURNS = ("left", "straight", "right")
EGO_HEIGHT = 1.56  # [m]

VEHICLE_MIX = (  # (category, probability, desired speed range [m/s])
    ("vehicle.car", 0.68, (8.0, 12.0)),
    ("vehicle.truck", 0.1, (7.0, 10.0)),
    ("vehicle.bus.rigid", 0.05, (6.0, 9.0)),
    ("vehicle.construction", 0.02, (5.0, 7.0)),
    ("vehicle.trailer", 0.02, (6.0, 8.0)),
    ("vehicle.motorcycle", 0.07, (9.0, 13.0)),
    ("vehicle.bicycle", 0.06, (4.0, 6.0)),
)
NARROW_OK = ("vehicle.car", "vehicle.motorcycle", "vehicle.bicycle")


@dataclass
class ScenePlan:
    location: str
    tile: Tile
    agents: list[Agent]  # the ego first
    hazards: list[dict] = field(default_factory=list)  # {"type", "agent" (index or None), "details"}
    route: str = "straight"  # "left", "right", "straight" (junction tiles) or "follow" (through roads)
    description: str = ""
    conflicts: dict[str, set[str]] = field(default_factory=dict)


def scene_spec(index: int) -> tuple[str | None, str]:
    """(hazard or None, route turn) of scene `index`: fixed cycles, so a few scenes cover every case."""
    cycle = HAZARDS + (None,)
    return cycle[index % len(cycle)], ROUTE_TURNS[(index + index // len(cycle)) % len(ROUTE_TURNS)]


def _size(category: str, rng: np.random.Generator) -> tuple[float, float, float]:
    length, w, h = CATEGORY_SIZES[category]
    f = rng.uniform(0.92, 1.08, 3)
    return (round(length * f[0], 3), round(w * f[1], 3), round(h * f[2], 3))


def _route(tile: Tile, first: Lane, rng: np.random.Generator, prefer: str | None = None) -> list[Lane]:
    lanes = [first]
    while lanes[-1].successors and len(lanes) < 6:
        options = [tile.lanes[s] for s in lanes[-1].successors]
        pick = [o for o in options if o.turn == prefer] if prefer else []
        lanes.append(pick[0] if pick else options[int(rng.integers(len(options)))])
    return lanes


def _path(lanes: list[Lane]) -> Path:
    return Path.from_curves([lane.curve for lane in lanes], [lane.id for lane in lanes])


def _lateral(path: Path, s: float, lane: Lane) -> float:
    """Signed lateral offset [m] of `lane`'s centreline from `path` near arc length s."""
    p = path.pose(s)[:2]
    lane_path = Path.from_curves([lane.curve], [lane.id])
    ls, _, _ = lane_path.project(p[None], 0.0, lane_path.length)
    q = lane_path.pose(float(np.nan_to_num(ls[0], nan=0.0)))[:2]
    _, lat, _ = path.project(q[None], s - 5.0, s + 5.0)
    return float(lat[0])


def _adjacent(tile: Tile, lane: Lane) -> list[Lane]:
    road, tag = lane.id.split("/")
    kind, k = tag.rstrip("0123456789"), int(tag[len(tag.rstrip("0123456789")):])
    out = []
    for kk in (k - 1, k + 1):
        lid = f"{road}/{kind}{kk}"
        if lid in tile.lanes:
            out.append(tile.lanes[lid])
    return out


def _ego_route(tile: Tile, turn: str, need_adjacent: bool, rng) -> tuple[list[Lane], str]:
    if tile.kind in ("curve", "narrow"):
        cands = [lane for lane in tile.lanes.values() if not need_adjacent or _adjacent(tile, lane)]
        cands = cands or list(tile.lanes.values())
        return [cands[int(rng.integers(len(cands)))]], "follow"
    options = []
    for lane in tile.lanes.values():
        if lane.connector or "/in" not in lane.id:
            continue
        if need_adjacent and not _adjacent(tile, lane):
            continue
        for c in lane.successors:
            if tile.lanes[c].turn == turn:
                options.append(lane)
    if not options:  # e.g. no such turn from a multi-lane arm: relax the adjacency wish
        return _ego_route(tile, turn, False, rng) if need_adjacent else ([], turn)
    first = options[int(rng.integers(len(options)))]
    return _route(tile, first, rng, prefer=turn), turn


def _pick_tile(hazard: str | None, turn: str, rng) -> str:
    if hazard == "narrow_road":
        return "narrow"
    u = rng.random()
    if turn == "straight" and hazard not in ("cut_in", "stopped_vehicle"):
        return "cross" if u < 0.45 else ("curve" if u < 0.8 else "tee")
    return "cross" if u < 0.7 else "tee"


class _Placer:
    """Keeps newly placed agents apart from the ones already there."""

    def __init__(self, agents: list[Agent]):
        self.agents = agents
        self.points: list[tuple[np.ndarray, float]] = []

    def free(self, xy: np.ndarray, radius: float) -> bool:
        return all(np.linalg.norm(xy - p) > radius + r for p, r in self.points)

    def add(self, agent: Agent, xy: np.ndarray) -> int:
        self.agents.append(agent)
        self.points.append((np.asarray(xy, dtype=float), max(agent.size[0], agent.size[1]) / 2))
        return len(self.agents) - 1


def plan_scene(loc: LocationMap, index: int, rng: np.random.Generator) -> ScenePlan:
    hazard, turn = scene_spec(index)
    tile = loc.tiles[_pick_tile(hazard, turn, rng)]
    lanes, route = _ego_route(tile, turn, hazard in ("cut_in", "stopped_vehicle"), rng)
    if not lanes:  # this tile lacks the turn (a tee): the cross tile has them all
        tile = loc.tiles["cross"]
        lanes, route = _ego_route(tile, turn, hazard in ("cut_in", "stopped_vehicle"), rng)
    path = _path(lanes)
    narrow = tile.kind == "narrow"
    v_d = float(rng.uniform(6.0, 8.0) if narrow else rng.uniform(8.0, 11.0))
    conn = next(((a, b) for lid, a, b in path.spans if lid.startswith("j/")), None)
    if conn is not None:
        lead = (7.0, 9.0) if hazard == "stopped_vehicle" else (5.0, 8.0)  # [s] room to overtake before the junction
        s0 = max(3.0, conn[0] - v_d * float(rng.uniform(*lead)))
    else:
        s0 = float(rng.uniform(3.0, 25.0))
    ego = Agent(
        "vehicle.car", (EGO_LENGTH, EGO_WIDTH, EGO_HEIGHT), "vehicle", path, s0, 0.0,
        v0=v_d * float(rng.uniform(0.75, 1.0)), v_desired=v_d, ego=True, headway=1.6, a_max=1.5, b_comf=3.0,
    )
    agents: list[Agent] = [ego]
    placer = _Placer(agents)
    placer.points.append((path.pose(s0 + 1.3)[:2], EGO_LENGTH / 2))
    plan = ScenePlan(loc.name, tile, agents, route=route, conflicts=connector_conflicts(tile))
    first_end = conn[0] if conn is not None else path.length
    adj = _adjacent(tile, lanes[0])
    ego_c = s0 + 1.3  # ego box centre on its path

    if hazard == "cut_in" and adj:
        d_adj = _lateral(path, ego_c + 8.0, adj[int(rng.integers(len(adj)))])
        size = _size("vehicle.car", rng)
        lc_at = float(rng.uniform(1.5, 3.0))
        dur = float(rng.uniform(1.8, 2.5))
        cut = Agent(
            "vehicle.car", size, "vehicle", path, ego_c + float(rng.uniform(6.0, 10.0)), d_adj,
            v0=ego.v0 + 1.0, v_desired=v_d + float(rng.uniform(1.0, 2.0)), headway=1.0,
            lane_change=LaneChange(0.0, dur, lc_at, forced=True),
            brake=Brake(lc_at + dur + 0.3, float(rng.uniform(2.5, 4.0)), 1.5), tags=["cut_in"],
        )
        k = placer.add(cut, path.pose(cut.s0, d_adj)[:2])
        plan.hazards.append({"type": "cut_in", "agent": k, "details": {"lane_change_at_s": lc_at}})
    elif hazard == "lead_brake":
        size = _size("vehicle.car" if rng.random() < 0.8 else "vehicle.truck", rng)
        at = float(rng.uniform(3.0, 6.0))
        decel = float(rng.uniform(5.5, 7.5))
        lead = Agent(
            "vehicle.car" if size[0] < 5.5 else "vehicle.truck", size, "vehicle", path,
            ego_c + float(rng.uniform(16.0, 24.0)), 0.0, v0=ego.v0, v_desired=v_d, headway=1.2,
            brake=Brake(at, decel, v_d / decel + float(rng.uniform(1.5, 3.0))), tags=["lead_brake"],
        )
        k = placer.add(lead, path.pose(lead.s0)[:2])
        plan.hazards.append({"type": "lead_brake", "agent": k, "details": {"brake_at_s": at, "decel": decel}})
    elif hazard == "stopped_vehicle":
        s_stop = min(ego_c + float(rng.uniform(35.0, 55.0)), first_end - 8.0)
        s_stop = max(s_stop, ego_c + 22.0)
        d_block = 0.0
        if adj:  # the ego starts in the blocked neighbour lane of its route and overtakes into the route's lane
            blocked = adj[int(rng.integers(len(adj)))]
            d_block = _lateral(path, s_stop, blocked)
            ego.d0 = _lateral(path, s0, blocked)
            ego.lane_change = LaneChange(0.0, 3.5, 0.0, when_blocked=True)
        x, y, h = path.pose(s_stop, d_block)
        cat = "vehicle.car" if rng.random() < 0.75 else "vehicle.truck"
        stopped = Agent(cat, _size(cat, rng), "static", pose=(float(x), float(y), float(h)), tags=["stopped_vehicle"])
        k = placer.add(stopped, np.array([x, y]))
        plan.hazards.append({"type": "stopped_vehicle", "agent": k, "details": {"overtake": bool(adj)}})
    elif hazard == "ped_step_out":
        s_p = min(ego_c + float(rng.uniform(40.0, 55.0)), first_end - 6.0)
        lane = lanes[0]
        lane_path = Path.from_curves([lane.right_edge], ["edge"]) if lane.right_edge is not None else None
        right = -lane.width / 2
        if lane_path is not None:
            q = path.pose(s_p)[:2]
            es, _, _ = lane_path.project(q[None], 0.0, lane_path.length)
            e = lane_path.pose(float(np.nan_to_num(es[0], nan=0.0)))[:2]
            _, lat, _ = path.project(e[None], s_p - 5, s_p + 5)
            right = float(lat[0])
        road = tile.roads[lane.road]
        x, y, h = path.pose(s_p, right - 1.2)
        nrm = np.array([-math.sin(h), math.cos(h)])
        start = np.array([x, y])
        walk = 2 * road.half_width + 2.4
        ped = Agent(
            "human.pedestrian.adult", _size("human.pedestrian.adult", rng), "pedestrian",
            Path.from_polyline(np.stack([start, start + walk * nrm])), 0.0, v_desired=float(rng.uniform(1.5, 2.2)),
            trigger_s=s_p, trigger_dist=float(rng.uniform(8.0, 12.0)), tags=["ped_step_out"],
        )
        k = placer.add(ped, start)
        plan.hazards.append({"type": "ped_step_out", "agent": k, "details": {"at_path_s": s_p - s0}})
    elif hazard == "narrow_road":
        road = tile.roads[lanes[0].road]
        plan.hazards.append({"type": "narrow_road", "agent": None, "details": {"lane_width": road.lane_width}})
        _kerb_objects(tile, road, placer, rng, count=int(rng.integers(4, 8)), gap=0.15)

    _background(tile, plan, placer, rng, path, s0, narrow)
    turn_text = {"left": "turn left", "right": "turn right", "straight": "go straight"}
    where = {"cross": "a four-way junction", "tee": "a T-junction", "curve": "a curvy road", "narrow": "a narrow road"}
    route_text = f"follow {where[tile.kind]}" if route == "follow" else f"{turn_text[route]} at {where[tile.kind]}"
    hz = ", ".join(h["type"] for h in plan.hazards) or "none"
    plan.description = f"hazards: {hz}; route: {route_text}; synthetic world"
    return plan


def _kerb_objects(tile: Tile, road, placer: _Placer, rng, count: int, gap: float) -> None:
    """Cones, barriers and parked cars just outside a road's edge (within `gap`+ of the boundary)."""
    n, w = road.lanes, road.lane_width
    length = road.centre.length
    cpath = Path.from_curves([road.centre], [road.id])
    for _ in range(count):
        side = 1.0 if rng.random() < 0.5 else -1.0
        s = float(rng.uniform(5.0, length - 5.0))
        kind = rng.choice(["movable_object.trafficcone", "movable_object.barrier", "vehicle.car"], p=[0.4, 0.3, 0.3])
        size = _size(str(kind), rng)
        off = n * w + gap + size[1] / 2
        reps = 1 if kind == "vehicle.car" else int(rng.integers(2, 5))
        for r in range(reps):
            ss = s + r * (size[0] + (2.0 if kind != "vehicle.car" else 0.0))
            if ss > length - 2:
                break
            x, y, h = cpath.pose(ss, side * off)
            if placer.free(np.array([x, y]), max(size[0], size[1]) / 2 + 0.3):
                placer.add(Agent(str(kind), size, "static", pose=(float(x), float(y), float(h))), np.array([x, y]))


def _background(tile: Tile, plan: ScenePlan, placer: _Placer, rng, ego_path: Path, ego_s0: float, narrow: bool):
    lanes = [lane for lane in tile.lanes.values() if not lane.connector and lane.curve.length > 20.0]
    n_veh = int(rng.integers(3, 7) if narrow else rng.integers(6, 14))
    ego_c = ego_s0 + 1.3
    for _ in range(n_veh * 4):
        if sum(a.kind == "vehicle" for a in plan.agents) > n_veh:
            break
        lane = lanes[int(rng.integers(len(lanes)))]
        mix = [m for m in VEHICLE_MIX if not narrow or m[0] in NARROW_OK]
        p = np.array([m[1] for m in mix])
        cat, _, (vlo, vhi) = mix[int(rng.choice(len(mix), p=p / p.sum()))]
        size = _size(cat, rng)
        s = float(rng.uniform(3.0, lane.curve.length - 3.0))
        lane_changes = None
        route_first, d0 = lane, 0.0
        adj = _adjacent(tile, lane)
        if adj and rng.random() < 0.2 and s < lane.curve.length - 40:
            route_first = adj[int(rng.integers(len(adj)))]
        route = _route(tile, route_first, rng)
        path = _path(route)
        if route_first is not lane:
            q = Path.from_curves([lane.curve], [lane.id]).pose(s)[:2]
            ps, lat, _ = path.project(q[None], 0.0, path.length)
            if np.isnan(ps[0]):
                continue
            s, d0 = float(ps[0]), float(lat[0])
            lane_changes = LaneChange(0.0, 3.5, float(rng.uniform(1.0, 10.0)))
        xy = path.pose(s, d0)[:2]
        if not placer.free(xy, max(size) / 2 + 5.0):
            continue
        es, elat, _ = ego_path.project(xy[None], ego_s0 - 40.0, ego_s0 + 60.0)
        if not np.isnan(es[0]) and abs(elat[0]) < 2.5 and -40.0 < es[0] - ego_c < 30.0:
            continue  # keep the ego's own lane clear around it (hazards put their actors there on purpose)
        v_d = float(rng.uniform(vlo, vhi)) * (0.8 if narrow else 1.0)
        agent = Agent(cat, size, "vehicle", path, s, d0, v0=v_d * float(rng.uniform(0.6, 1.0)), v_desired=v_d,
                      headway=float(rng.uniform(1.2, 1.8)), a_max=float(rng.uniform(1.2, 2.0)), lane_change=lane_changes)
        placer.add(agent, xy)
    # parked cars on the verges, roadwork objects on the kerbs
    for road in tile.roads.values():
        cpath = Path.from_curves([road.centre], [road.id])
        off = road.half_width + WALKWAY_WIDTH + 1.6
        for _ in range(int(rng.integers(0, 3))):
            size = _size("vehicle.car", rng)
            side = 1.0 if rng.random() < 0.5 else -1.0
            x, y, h = cpath.pose(float(rng.uniform(5.0, road.centre.length - 5.0)), side * off)
            h = h if rng.random() < 0.5 else h + math.pi
            if placer.free(np.array([x, y]), 3.0):
                placer.add(Agent("vehicle.car", size, "static", pose=(float(x), float(y), float(h))), np.array([x, y]))
    if not narrow and rng.random() < 0.6:
        road = list(tile.roads.values())[int(rng.integers(len(tile.roads)))]
        _kerb_objects(tile, road, placer, rng, count=int(rng.integers(1, 3)), gap=0.4)
    # pedestrians: walkers on walkways, people waiting to cross at the zebra crossings
    for _ in range(int(rng.integers(3, 9))):
        road = list(tile.roads.values())[int(rng.integers(len(tile.roads)))]
        side = 1.0 if rng.random() < 0.5 else -1.0
        line = road.centre.offset(side * (road.half_width + WALKWAY_WIDTH / 2)).polyline(0.05)
        if rng.random() < 0.5:
            line = line[::-1]
        wp = Path.from_polyline(line)
        s = float(rng.uniform(0.0, wp.length * 0.8))
        xy = wp.pose(s)[:2]
        if not placer.free(xy, 1.0):
            continue
        standing = rng.random() < 0.25
        ped = Agent("human.pedestrian.adult", _size("human.pedestrian.adult", rng), "pedestrian", wp, s,
                    v_desired=float(rng.uniform(1.0, 1.5)), start_time=1e9 if standing else 0.0)
        placer.add(ped, xy)
    for _poly, road_id, s_mid in tile.crossings:
        if rng.random() < 0.5:
            continue
        road = tile.roads[road_id]
        cpath = Path.from_curves([road.centre], [road.id])
        side = 1.0 if rng.random() < 0.5 else -1.0
        off = road.half_width + 1.0
        s = s_mid + float(rng.uniform(-CROSSING_WIDTH / 4, CROSSING_WIDTH / 4))
        a, b = cpath.pose(s, side * off)[:2], cpath.pose(s, -side * off)[:2]
        along = cpath.pose(s + 12.0, -side * off)[:2]
        if not placer.free(a, 1.0):
            continue
        ped = Agent("human.pedestrian.adult", _size("human.pedestrian.adult", rng), "pedestrian",
                    Path.from_polyline(np.stack([a, b, along])), 0.0, v_desired=float(rng.uniform(1.1, 1.6)),
                    start_time=float(rng.uniform(0.0, 10.0)), wait_for_gap=True)
        placer.add(ped, a)
