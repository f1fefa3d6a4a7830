"""Write a location's map as the devkit reads it: `maps/expansion/<location>.json` and a `MapMask` PNG.

The expansion JSON follows the schema of nuScenes map expansion v1.3: geometric layers (node, line, polygon),
the polygon layers (drivable_area, road_segment, road_block, lane, ped_crossing, walkway, stop_line,
carpark_area, lane_connector), the line layers (road_divider, lane_divider, traffic_light), arcline_path_3
(one arcline per straight or arc piece of every lane and connector) and connectivity. Unused layers are empty.
The mask is the binary drivable area at 0.1 m/px with its origin at the bottom-left, as `MapMask` expects.
"""

from __future__ import annotations

import json
import os
from pathlib import Path as FsPath

import numpy as np

from vad.synth.tokens import make_token
from vad.synth.world import LocationMap

MAP_VERSION = "1.3"
MASK_RESOLUTION = 0.1  # [m/px], the devkit's native map-mask resolution
LINE_NODE_SPACING = 2.0  # [m] most between two nodes of a line: the devkit finds a line in a patch by its nodes


class _Geometry:
    """The node / line / polygon layers, with tokens drawn from one namespace."""

    def __init__(self, ns: str):
        self.ns = ns
        self.nodes: list[dict] = []
        self.lines: list[dict] = []
        self.polygons: list[dict] = []

    def _tok(self, kind: str, k: int) -> str:
        return make_token(self.ns, kind, k)

    def node_list(self, pts: np.ndarray) -> list[str]:
        toks = []
        for x, y in np.asarray(pts, dtype=np.float64):
            t = self._tok("node", len(self.nodes))
            self.nodes.append({"token": t, "x": float(x), "y": float(y)})
            toks.append(t)
        return toks

    def line(self, pts: np.ndarray) -> str:
        """A line record through `pts` (N, 2) [m], with nodes added on long pieces (at most LINE_NODE_SPACING
        apart): `NuScenesMap.get_records_in_patch` keeps a line only if one of its nodes lies in the patch."""
        pts = np.asarray(pts, dtype=np.float64)
        dense = [pts[:1]]
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / LINE_NODE_SPACING)))
            dense.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
        t = self._tok("line", len(self.lines))
        self.lines.append({"token": t, "node_tokens": self.node_list(np.concatenate(dense))})
        return t

    def polygon(self, exterior: np.ndarray, holes: list[np.ndarray] = ()) -> str:
        ext = np.asarray(exterior, dtype=np.float64)
        if np.allclose(ext[0], ext[-1]):
            ext = ext[:-1]
        t = self._tok("polygon", len(self.polygons))
        self.polygons.append(
            {
                "token": t,
                "exterior_node_tokens": self.node_list(ext),
                "holes": [{"node_tokens": self.node_list(np.asarray(h)[:-1])} for h in holes],
            }
        )
        return t


def _shapely_polys(geom) -> list:
    return list(geom.geoms) if geom.geom_type == "MultiPolygon" else [geom]


def build_map_json(loc: LocationMap, seed: int) -> dict:
    """The expansion JSON object of one location."""
    ns = f"{seed}/map/{loc.name}"
    g = _Geometry(ns)
    layers: dict[str, list] = {k: [] for k in (
        "drivable_area", "road_segment", "road_block", "lane", "ped_crossing", "walkway", "stop_line",
        "carpark_area", "road_divider", "lane_divider", "traffic_light", "lane_connector")}
    arclines: dict[str, list] = {}
    connectivity: dict[str, dict] = {}

    def rec_token(layer: str, *key) -> str:
        return make_token(ns, layer, *key)

    for kind, tile in loc.tiles.items():
        da_tok = rec_token("drivable_area", kind)
        polys = [g.polygon(np.asarray(p.exterior.coords), [np.asarray(i.coords) for i in p.interiors])
                 for p in _shapely_polys(tile.drivable())]
        layers["drivable_area"].append({"token": da_tok, "polygon_tokens": polys})
        seg_tok = {}
        for rid, road in tile.roads.items():
            seg_tok[rid] = rec_token("road_segment", kind, rid)
            layers["road_segment"].append({
                "token": seg_tok[rid], "polygon_token": g.polygon(road.strip(road.half_width, -road.half_width)),
                "is_intersection": False, "drivable_area_token": da_tok})
            layers["road_divider"].append({
                "token": rec_token("road_divider", kind, rid), "line_token": g.line(road.centre.polyline()),
                "road_segment_token": seg_tok[rid]})
        if tile.junction is not None:
            layers["road_segment"].append({
                "token": rec_token("road_segment", kind, "junction"), "polygon_token": g.polygon(tile.junction),
                "is_intersection": True, "drivable_area_token": da_tok})
        for k, (pts, _rid) in enumerate(tile.lane_dividers):
            line_tok = g.line(pts)
            node_toks = next(ln["node_tokens"] for ln in g.lines if ln["token"] == line_tok)
            layers["lane_divider"].append({
                "token": rec_token("lane_divider", kind, k), "line_token": line_tok,
                "lane_divider_segments": [{"node_token": t, "segment_type": "SINGLE_DASHED_WHITE"} for t in node_toks]})
        for k, (poly, rid, _) in enumerate(tile.crossings):
            layers["ped_crossing"].append({
                "token": rec_token("ped_crossing", kind, k), "polygon_token": g.polygon(poly),
                "road_segment_token": seg_tok[rid]})
        for k, poly in enumerate(tile.walkways):
            layers["walkway"].append({"token": rec_token("walkway", kind, k), "polygon_token": g.polygon(poly)})
        lane_tok = {lid: lane_token(seed, loc.name, kind, lid) for lid in tile.lanes}
        for lid, lane in tile.lanes.items():
            tok = lane_tok[lid]
            poly_tok = g.polygon(lane.polygon())
            if lane.connector:
                layers["lane_connector"].append({"token": tok, "polygon_token": poly_tok})
            else:
                left = lane.left_edge.polyline()
                right = lane.right_edge.polyline()
                layers["lane"].append({
                    "token": tok, "polygon_token": poly_tok, "lane_type": "CAR",
                    "from_edge_line_token": g.line(np.stack([left[0], right[0]])),
                    "to_edge_line_token": g.line(np.stack([left[-1], right[-1]])),
                    "left_lane_divider_segments": [
                        {"node_token": t, "segment_type": lane.left_type} for t in g.node_list(left)],
                    "right_lane_divider_segments": [
                        {"node_token": t, "segment_type": lane.right_type} for t in g.node_list(right)],
                })
            arclines[tok] = lane.curve.arclines()
            connectivity[tok] = {"incoming": [lane_tok[p] for p in lane.predecessors],
                                 "outgoing": [lane_tok[s] for s in lane.successors]}
    return {
        "version": MAP_VERSION,
        "canvas_edge": [float(loc.canvas_edge[0]), float(loc.canvas_edge[1])],
        "node": g.nodes, "line": g.lines, "polygon": g.polygons,
        **layers,
        "arcline_path_3": arclines,
        "connectivity": connectivity,
    }


def lane_token(seed: int, location: str, tile_kind: str, lane_id: str) -> str:
    return make_token(seed, "map", location, "lane", tile_kind, lane_id)


def write_json(obj, path: FsPath) -> None:
    """Write JSON under a temporary name, then rename (never a half-written file under the real name)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(obj, f, separators=(",", ":"))
    os.replace(tmp, path)


def write_mask(loc: LocationMap, path: FsPath) -> None:
    """Binary drivable-area PNG (0 / 255) at MASK_RESOLUTION, origin bottom-left (row 0 is the top, max y)."""
    from PIL import Image, ImageDraw

    w = int(np.ceil(loc.canvas_edge[0] / MASK_RESOLUTION))
    h = int(np.ceil(loc.canvas_edge[1] / MASK_RESOLUTION))
    img = Image.new("L", (w, h), 0)
    draw = ImageDraw.Draw(img)

    def px(pts):
        pts = np.asarray(pts)
        return [(float(x / MASK_RESOLUTION), float(h - y / MASK_RESOLUTION)) for x, y in pts]

    for tile in loc.tiles.values():
        for p in _shapely_polys(tile.drivable()):
            draw.polygon(px(p.exterior.coords), fill=255)
            for hole in p.interiors:
                draw.polygon(px(hole.coords), fill=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.png")
    img.save(tmp, compress_level=1)
    os.replace(tmp, path)
