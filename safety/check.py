"""The independent verifier: margins and pass/fail of a trajectory against every enabled constraint.

Independent of both backends: python-fcl oriented boxes (safety.collision) along the continuous trajectory,
shapely distances and crossings for the boundaries, headings against the dividers, and the kinematic limits.
`verify(inp, plan, cfg)` is what the filter calls before it names anything `solved`; the evaluation uses it
for raw and filtered plans alike, and `trajectory_collisions` (re-exported) for the collision metric.

Pass rule (docs/safety_filter.md): a clearance that holds at t0 must hold at every pose after t0; one that
is already short at t0 (h0 < 0) must satisfy h(tau) >= h0 * (1 - barrier_rate)^tau (tau in steps, never
worse when the rate is 0); the real footprint never touches an agent after t0, whatever t0 looks like.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import shapely

from safety.collision import min_clearance, trajectory_collisions
from safety.input import BOUNDARY, DIVIDER, FilterInput
from safety.kinematics import kinematic_violations
from safety.poses import box_corners, headings, substep_poses, wrap_angle
from safety.result import Margins
from safety.tracks import Tracks, agent_tracks, interpolate

__all__ = ["Verification", "verify", "trajectory_collisions", "barrier_bound"]


@dataclass(frozen=True)
class Verification:
    margins: Margins
    t0: Margins  # the same clearances at t0 (ego at the origin, heading 0)
    ok: bool  # every enabled constraint (with the t0 rule) and the kinematic limits hold
    kinematics_ok: bool
    failures: tuple[str, ...]
    shortfall: float = 0.0  # summed worst shortfall of the enabled constraints [m | rad], collision x10


def barrier_bound(h0: np.ndarray, times: np.ndarray, cfg) -> np.ndarray:
    """Lower bound on a clearance at `times` [steps] given its t0 value h0 (broadcast)."""
    h0 = np.asarray(h0, np.float64)
    if not cfg.t0_relaxation:
        return np.zeros(np.broadcast_shapes(h0.shape, np.shape(times)))
    return np.minimum(h0, 0.0) * (1.0 - cfg.barrier_rate) ** np.asarray(times)


def _ego_centers(pos: np.ndarray, yaw: np.ndarray, ego) -> np.ndarray:
    return pos + ego.rear_axle_to_center * np.stack([np.cos(yaw), np.sin(yaw)], -1)


def _agents(inp, cfg, tracks: Tracks, pos, yaw, times, failures, short_out) -> tuple[float, float, float, float]:
    """(margin, t0 margin, collision margin, t0 collision); appends failures and the worst shortfall."""
    if len(tracks) == 0:
        return math.inf, math.inf, math.inf, math.inf
    ego = inp.ego
    S = pos.shape[1]
    P = pos.shape[0] * S
    e_pos, e_yaw = pos.reshape(P, 2), yaw.reshape(P)
    e_ctr = _ego_centers(e_pos, e_yaw, ego)
    a_pos, a_yaw = interpolate(tracks, S)
    A = len(tracks)
    a_pos, a_yaw = a_pos.reshape(A, P, 2), a_yaw.reshape(A, P)
    tau = times.reshape(P)
    c0 = _ego_centers(np.zeros((1, 2)), np.zeros(1), ego)
    # real footprint: never touches after t0
    real = (ego.length, ego.width)
    key = _tracks_key(tracks)
    coll0 = _cached(inp, ("coll0", key), lambda: min_clearance(
        c0, np.zeros(1), real, tracks.centers[:, :1], tracks.yaws[:, :1], tracks.sizes, 0.0)[1])
    vals, coll = min_clearance(e_ctr, e_yaw, real, a_pos, a_yaw, tracks.sizes, cfg.tolerance)
    if coll < -cfg.tolerance:
        failures.append(f"collision: real footprint overlaps an agent by {-coll:.3f} m")
        short_out.append(10.0 * -coll)
    if cfg.agent_rule == "centre":
        d = a_pos - e_ctr[None]  # fixed ego t0 axes
        h = np.maximum(np.abs(d[..., 0]) - cfg.agent_front_margin, np.abs(d[..., 1]) - cfg.agent_side_margin)
        d0 = tracks.centers[:, 0] - c0
        h0 = np.maximum(np.abs(d0[:, 0]) - cfg.agent_front_margin, np.abs(d0[:, 1]) - cfg.agent_side_margin)
        bound = barrier_bound(h0[:, None], tau[None], cfg)
        margin = float(h.min())
    else:
        size = (ego.length + 2 * cfg.agent_front_margin, ego.width + 2 * cfg.agent_side_margin)
        h0 = _cached(inp, ("h0", key, size), lambda: min_clearance(
            c0, np.zeros(1), size, tracks.centers[:, :1], tracks.yaws[:, :1], tracks.sizes, np.inf)[0][:, 0])
        bound = barrier_bound(h0[:, None], tau[None], cfg)
        h, margin = min_clearance(e_ctr, e_yaw, size, a_pos, a_yaw, tracks.sizes, bound + cfg.tolerance)
    short = h < bound - cfg.tolerance
    if short.any():
        a, p = np.unravel_index(int(np.argmax(bound - h)), h.shape)
        short_out.append(float(bound[a, p] - h[a, p]))
        failures.append(f"agent: clearance {h[a, p]:.3f} m < bound {bound[a, p]:.3f} m "
                        f"(agent {int(tracks.agent[a])}, t={tau[p]:.2f} steps)")
    return margin, float(h0.min()), coll, coll0


def _footprints(pos, yaw, ego) -> tuple[np.ndarray, np.ndarray]:
    """Footprint polygons (P,) and their joint bounding box (4,)."""
    ctr = _ego_centers(pos, yaw, ego)
    corners = box_corners(ctr, yaw, np.full(yaw.shape, ego.length), np.full(yaw.shape, ego.width))
    flat = corners.reshape(-1, 2)
    return shapely.polygons(corners), np.concatenate([flat.min(0), flat.max(0)])


_CACHE: OrderedDict = OrderedDict()  # id(input) -> (input, {key: value}): per-scene values reused across candidates


def _cached(inp, key, make):
    """`make()` once per (scene, key) while the scene is among the last few verified (identity-checked)."""
    entry = _CACHE.get(id(inp))
    if entry is None or entry[0] is not inp:
        entry = (inp, {})
        _CACHE[id(inp)] = entry
        while len(_CACHE) > 8:
            _CACHE.popitem(last=False)
    if key not in entry[1]:
        entry[1][key] = make()
    return entry[1][key]


def _tracks_key(tracks: Tracks) -> int:
    return hash((tracks.centers.tobytes(), tracks.yaws.tobytes(), tracks.sizes.tobytes()))


def _line(points: np.ndarray):
    """A shapely line without repeated consecutive points (GEOS distances turn NaN on zero-length segments);
    a point where nothing moves."""
    pts = np.asarray(points, np.float64)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    return shapely.LineString(pts) if len(pts) >= 2 else shapely.Point(pts[0])


def _map_lines(inp, label: int, cfg) -> list:
    return _cached(inp, ("lines", label, cfg.map_score_threshold), lambda: [
        _line(p) for p, lab, s in
        zip(inp.map_points, inp.map_labels, inp.map_scores, strict=True)
        if lab == label and s >= cfg.map_score_threshold])


def _line_array(inp, label: int, cfg) -> tuple[np.ndarray, np.ndarray]:
    """The scene's lines of a class as an object array and their bounds (L, 4), once per scene."""
    def make():
        arr = np.asarray(_map_lines(inp, label, cfg), dtype=object)
        return arr, (shapely.bounds(arr) if len(arr) else np.zeros((0, 4)))
    return _cached(inp, ("line_array", label, cfg.map_score_threshold), make)


def _near(bounds: np.ndarray, bbox: np.ndarray, dist: float) -> np.ndarray:
    """(L,) bool: lines whose bounding box (L, 4) comes within `dist` of bbox (xmin, ymin, xmax, ymax)."""
    b = bounds
    return ((b[:, 0] <= bbox[2] + dist) & (b[:, 2] >= bbox[0] - dist)
            & (b[:, 1] <= bbox[3] + dist) & (b[:, 3] >= bbox[1] - dist))


def _boundary(inp, cfg, polys, bbox, poly0, path, times, failures, short_out) -> tuple[float, float]:
    reach = cfg.boundary_margin + cfg.prefilter_distance
    all_lines, bounds = _line_array(inp, BOUNDARY, cfg)
    near = _near(bounds, bbox, reach)
    if not near.any():
        return math.inf, math.inf
    lines = all_lines[near]
    dist = shapely.distance(lines[:, None], polys[None, :]) - cfg.boundary_margin  # (B, P)
    h0_all = _cached(inp, ("boundary_h0", BOUNDARY, cfg.map_score_threshold, cfg.boundary_margin),
                     lambda: shapely.distance(all_lines, poly0) - cfg.boundary_margin)  # plan-independent
    h0 = h0_all[near]  # (B,)
    crossed = shapely.crosses(lines, path) | shapely.intersects(lines, path)
    dist[crossed] = np.minimum(dist[crossed], -cfg.boundary_margin)
    bound = barrier_bound(h0[:, None], times[None], cfg)
    short = dist < bound - cfg.tolerance
    if short.any():
        b, p = np.unravel_index(int(np.argmax(bound - dist)), dist.shape)
        short_out.append(float(bound[b, p] - dist[b, p]))
        failures.append(f"boundary: {'crossed' if crossed[b] else f'margin {dist[b, p]:.3f} m'} "
                        f"< bound {bound[b, p]:.3f} m at t={times[p]:.2f} steps")
    return float(dist.min()), float(h0.min())


def _heading_margin(polys, yaws, lines, cfg) -> np.ndarray:
    """(P,) allowed minus actual heading error against dividers within the radius (inf where none)."""
    out = np.full(len(polys), np.inf)
    if len(lines) == 0:
        return out
    d = shapely.distance(lines[:, None], polys[None, :])  # (D, P)
    li, pi = np.nonzero(d <= cfg.divider_radius)
    if len(li) == 0:
        return out
    near = shapely.get_point(shapely.shortest_line(lines[li], polys[pi]), 0)  # the point on the divider
    s = shapely.line_locate_point(lines[li], near)
    length = shapely.length(lines[li])
    a = shapely.get_coordinates(shapely.line_interpolate_point(lines[li], np.clip(s - 0.05, 0, length)))
    b = shapely.get_coordinates(shapely.line_interpolate_point(lines[li], np.clip(s + 0.05, 0, length)))
    direction = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
    err = np.abs(wrap_angle(yaws[pi] - direction))
    err = np.minimum(err, np.pi - err)
    np.minimum.at(out, pi, cfg.max_heading_error - err)
    return out


def _direction(inp, cfg, polys, bbox, yaws, poly0, times, failures, short_out) -> tuple[float, float]:
    all_lines, bounds = _line_array(inp, DIVIDER, cfg)
    near = _near(bounds, bbox, cfg.divider_radius)
    if not near.any():
        return math.inf, math.inf
    m = _heading_margin(polys, yaws, all_lines[near], cfg)
    # plan-independent: every divider within the radius of the t0 footprint is among the near ones (the
    # joint bbox holds the t0 footprint's), so the t0 margin over all dividers is the same
    h0 = _cached(inp, ("direction_h0", cfg.map_score_threshold, cfg.divider_radius, cfg.max_heading_error),
                 lambda: float(_heading_margin(np.asarray([poly0]), np.zeros(1), all_lines, cfg)[0]))
    bound = barrier_bound(h0, times, cfg)
    short = m < bound - cfg.tolerance
    if short.any():
        p = int(np.argmax(bound - m))
        short_out.append(float(bound[p] - m[p]))
        failures.append(f"direction: heading margin {m[p]:.3f} rad < bound {float(bound[p]):.3f} at t={times[p]:.2f}")
    return float(m.min()), h0


def verify(inp: FilterInput, plan: np.ndarray, cfg, tracks: Tracks | None = None) -> Verification:
    """Margins of `plan` (T, 2) in the scene of `inp` (a validated FilterInput) and whether it passes.

    `cfg` is a FilterConfig; its switches select the constraints; margins of switched-off constraints are
    still computed and reported. `tracks`: precomputed agent tracks (safety.tracks.agent_tracks).
    """
    plan = np.asarray(plan, np.float64)
    failures: list[str] = []
    yaw = headings(plan)
    pos, yaws, times = substep_poses(plan, yaw, cfg.verify_substeps)
    P = pos.shape[0] * pos.shape[1]
    tau = times.reshape(P)
    tracks = agent_tracks(inp, cfg) if tracks is None else tracks
    agent_f: list[str] = []
    agent_s: list[float] = []
    am, am0, cm, cm0 = _agents(inp, cfg, tracks, pos, yaws, times, agent_f, agent_s)
    polys, bbox = _footprints(pos.reshape(P, 2), yaws.reshape(P), inp.ego)
    poly0, bbox0 = _cached(inp, ("t0_footprint",), lambda: _footprints(np.zeros((1, 2)), np.zeros(1), inp.ego))
    poly0 = poly0[0]
    bbox = np.concatenate([np.minimum(bbox[:2], bbox0[:2]), np.maximum(bbox[2:], bbox0[2:])])
    path = _line(np.vstack([np.zeros((1, 2)), plan]))
    bound_f: list[str] = []
    bound_s: list[float] = []
    bm, bm0 = _boundary(inp, cfg, polys, bbox, poly0, path, tau, bound_f, bound_s)
    dir_f: list[str] = []
    dir_s: list[float] = []
    dm, dm0 = _direction(inp, cfg, polys, bbox, yaws.reshape(P), poly0, tau, dir_f, dir_s)
    kin = kinematic_violations(plan, inp.dt, inp.ego.speed, inp.ego.accel, cfg, cfg.tolerance)
    shortfall = 0.0
    if cfg.agents:
        failures += agent_f
        shortfall += sum(agent_s)
    if cfg.boundary:
        failures += bound_f
        shortfall += sum(bound_s)
    if cfg.direction:
        failures += dir_f
        shortfall += sum(dir_s)
    if cfg.kinematics:
        failures += [f"kinematics: {k}" for k in kin]
    return Verification(margins=Margins(am, bm, dm, cm), t0=Margins(am0, bm0, dm0, cm0), ok=not failures,
                        kinematics_ok=not kin, failures=tuple(failures), shortfall=shortfall)
