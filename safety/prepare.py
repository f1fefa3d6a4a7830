"""Per-scene preparation shared by the backends: agent tracks and map points near the plan, t0 clearances.

Pre-filtering keeps the problem's active set small (a standard trick): agent tracks whose box never comes
within `prefilter_distance` of the inflated footprint along the raw plan, and map points farther than that
from the footprint, are dropped before any linearisation. Map polylines are resampled to
`resample_spacing`, so point distances overestimate the true polyline distance by at most
spacing^2 / (8 * distance) (3 cm at 1 m for 0.5 m), which the solver buffer (4 cm) covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from safety.input import BOUNDARY, DIVIDER, FilterInput
from safety.linearize_kernels import agent_separation
from safety.map_resample import resample
from safety.poses import headings
from safety.tracks import Tracks, agent_tracks

_NO_AXES = np.zeros((0, 0, 2))  # agent_separation's earlier axes, unread without the consistency pass


@dataclass(frozen=True)
class MapPoints:
    points: np.ndarray  # (N, 2) [m]
    tangents: np.ndarray  # (N, 2) unit direction of the polyline at each point
    normals: np.ndarray  # (N, 2) unit normal pointing to the side the ego's t0 footprint centre is on
    element: np.ndarray  # (N,) index of the polyline (0..E-1 among those kept)
    h0: np.ndarray  # (E,) t0 clearance per polyline: boundary distance minus margin [m]; divider unused
    count: int  # E
    d0: np.ndarray  # (N,) signed distance [m] from the ego box at t0 to each point


@dataclass(frozen=True)
class Prepared:
    inp: FilterInput
    tracks: Tracks  # kept tracks, nearest first
    h0_inflated: np.ndarray  # (A,) t0 SAT clearance of the inflated footprint (or the centre rule) [m]
    boundaries: MapPoints
    dividers: MapPoints
    h0_direction: float  # t0 heading margin [rad] (inf where no divider is near)
    deadline: float = math.inf  # time.perf_counter() after which a backend starts no new round (time_budget_ms)
    verify_s: float = 0.0  # [s] under a budget, the wrapper's estimate of one candidate's verification after it
    cache: dict = field(default_factory=dict, compare=False, repr=False)  # plan-independent values, per scene


def _ego_pose_points(inp: FilterInput) -> np.ndarray:
    """(T+1, 2) footprint centres along the raw plan (heading from the motion), t0 first."""
    yaw = np.concatenate([[0.0], headings(inp.plan)])
    pos = np.vstack([np.zeros((1, 2)), inp.plan])
    return pos + inp.ego.rear_axle_to_center * np.stack([np.cos(yaw), np.sin(yaw)], 1)


@njit(cache=True)
def _point_reach(q, centres, c0x, c0y, hl, hw):
    """Per map point q (N, 2): the distance [m] to the nearest footprint centre of `centres` (K, 2), and
    the signed distance from the ego box at t0 (centre (c0x, c0y), heading +x, half sizes hl, hw) to it:
    the results of numpy's norm and of safety.separation.point_separation, compiled (one pass)."""
    n, k = q.shape[0], centres.shape[0]
    near = np.empty(n)
    d0 = np.empty(n)
    for i in range(n):
        best = np.inf
        for j in range(k):
            dx, dy = q[i, 0] - centres[j, 0], q[i, 1] - centres[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            if r < best:
                best = r
        near[i] = best
        # the box is axis-aligned: its local frame is the world's (point_separation's rotation by
        # cos 0 = 1, sin 0 = 0 leaves every number as it is)
        ax, ay = abs(q[i, 0] - c0x) - hl, abs(q[i, 1] - c0y) - hw
        ox, oy = max(ax, 0.0), max(ay, 0.0)
        out = math.sqrt(ox * ox + oy * oy)
        d0[i] = max(ax, ay) if out <= 1e-12 else out
    return near, d0


def _map_points(inp: FilterInput, label: int, cfg, centres: np.ndarray, reach: float,
                ego_box: tuple[float, float], threshold: float) -> MapPoints:
    chosen = [p for p, lab, s in zip(inp.map_points, inp.map_labels, inp.map_scores, strict=True)
              if lab == label and s >= cfg.map_score_threshold]
    q, t, line = resample(chosen, cfg.resample_spacing)  # every polyline has >= 2 points here
    c0 = np.array([inp.ego.rear_axle_to_center, 0.0])
    d, d0 = _point_reach(q, centres, c0[0], c0[1], ego_box[0], ego_box[1])
    near = d <= reach
    if not near.any():
        return MapPoints(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int), np.zeros(0), 0,
                         np.zeros(0))
    has = np.zeros(len(chosen), bool)  # polylines with a point within reach; the others are dropped
    has[line[near]] = True
    h0 = np.minimum.reduceat(d0, np.searchsorted(line, np.arange(len(chosen))))[has] - threshold
    tan = t[near]
    nrm = np.stack([-tan[:, 1], tan[:, 0]], 1)
    side = np.where(((c0 - q[near]) * nrm).sum(1) >= 0, 1.0, -1.0)
    element = (np.cumsum(has) - 1)[line[near]]
    return MapPoints(q[near], tan, nrm * side[:, None], element, h0, int(has.sum()), d0[near])


def prepare(inp: FilterInput, cfg, tracks: Tracks | None = None, deadline: float = math.inf,
            verify_s: float = 0.0) -> Prepared:
    ego = inp.ego
    centres = _ego_pose_points(inp)  # (T+1, 2)
    half_diag = 0.5 * np.hypot(ego.length, ego.width)
    tracks = agent_tracks(inp, cfg) if tracks is None else tracks
    h0 = np.zeros(0)
    if len(tracks):
        r_inf = 0.5 * np.hypot(ego.length + 2 * cfg.agent_front_margin, ego.width + 2 * cfg.agent_side_margin)
        r_ag = 0.5 * np.hypot(tracks.sizes[:, 0], tracks.sizes[:, 1])
        gap = np.linalg.norm(tracks.centers - centres[None], axis=-1).min(1) - r_inf - r_ag
        order = np.argsort(gap)
        order = order[gap[order] <= cfg.prefilter_distance]
        tracks = tracks.subset(order)
        c0 = np.array([ego.rear_axle_to_center, 0.0])
        if cfg.agent_rule == "centre":
            d = tracks.centers[:, 0] - c0
            h0 = np.maximum(np.abs(d[:, 0]) - cfg.agent_front_margin, np.abs(d[:, 1]) - cfg.agent_side_margin)
        else:
            # box_separation's numbers, from the compiled pass the solver rounds use (one pose, t0)
            hl, hw = ego.length / 2, ego.width / 2
            h0 = agent_separation(c0[None], np.zeros(1), np.ascontiguousarray(tracks.centers[:, :1]),
                                  np.ascontiguousarray(tracks.yaws[:, :1]), tracks.sizes[:, 0] / 2,
                                  tracks.sizes[:, 1] / 2, hl, hw, hl + cfg.agent_front_margin,
                                  hw + cfg.agent_side_margin, False, _NO_AXES, _NO_AXES, False)[2][:, 0]
    box = (ego.length / 2, ego.width / 2)
    bnd = _map_points(inp, BOUNDARY, cfg, centres, half_diag + cfg.boundary_margin + cfg.prefilter_distance, box,
                      cfg.boundary_margin)
    div = _map_points(inp, DIVIDER, cfg, centres, half_diag + cfg.divider_radius + cfg.prefilter_distance, box, 0.0)
    h0_dir = np.inf
    if div.count:
        d0 = div.d0  # the t0 box to each point (point_separation's numbers, from the compiled map pass)
        near = d0 <= cfg.divider_radius
        if near.any():
            ang = np.arctan2(div.tangents[near, 1], div.tangents[near, 0])
            err = np.abs(np.pi - np.mod(np.pi - ang, 2 * np.pi))
            err = np.minimum(err, np.pi - err)
            per_elem = np.full(div.count, np.inf)
            np.minimum.at(per_elem, div.element[near], np.where(d0[near] <= cfg.divider_radius, err, np.inf))
            h0_dir = float(cfg.max_heading_error - per_elem[np.isfinite(per_elem)].max())
    return Prepared(inp, tracks, np.asarray(h0, np.float64), bnd, div, h0_dir, deadline, verify_s)
