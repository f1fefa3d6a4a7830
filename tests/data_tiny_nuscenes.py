"""A tiny hand-made nuScenes-format dataset for the converter tests (one scene, known geometry).

Road frame: a straight road along +x (y in [-4, 4]) with a divider at y = 0 and a crossing at x in [20, 24].
The ego drives at 5 m/s along y = 0 for 3 s, then turns left on a 15 m arc. A car drives 10 m ahead of the ego
at the same speed for the first six keyframes; a traffic cone stands at (8, 2); a pedestrian stands out of
range at (5, 20); an animal (no detection class) stands at (6, 0). The road frame sits in the global frame
at ORIGIN with heading YAW0, so every test also exercises the global -> ego rotation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image
from pyquaternion import Quaternion

VERSION = "v1.0-mini"
SCENE = "scene-0061"  # an official mini_train scene name, so the official split applies
LOCATION = "singapore-onenorth"
ORIGIN = np.array([100.0, 200.0])
YAW0 = 0.5
N_KEYFRAMES = 12
SPEED = 5.0
TURN_AT = 3.0  # [s]
RADIUS = 15.0
IMG_W, IMG_H = 160, 90
CAMS = {"CAM_FRONT": 0.0, "CAM_FRONT_RIGHT": -0.96, "CAM_FRONT_LEFT": 0.96, "CAM_BACK": np.pi,
        "CAM_BACK_LEFT": 1.92, "CAM_BACK_RIGHT": -1.92}  # fmt: skip


def ego_local(t: float) -> tuple[float, float, float]:
    """(x, y, yaw) of the ego rear axle in the road frame at time t [s]."""
    s = SPEED * t
    s0 = SPEED * TURN_AT
    if s <= s0:
        return s, 0.0, 0.0
    a = (s - s0) / RADIUS
    return s0 + RADIUS * np.sin(a), RADIUS * (1 - np.cos(a)), a


def to_global(x: float, y: float, yaw: float = 0.0) -> tuple[list[float], list[float]]:
    c, s = np.cos(YAW0), np.sin(YAW0)
    p = ORIGIN + np.array([c * x - s * y, s * x + c * y])
    return [float(p[0]), float(p[1]), 0.0], list(Quaternion(axis=[0, 0, 1], angle=YAW0 + yaw).elements)


def _camera_rotation(yaw: float) -> list[float]:
    base = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # camera (right, down, fwd) -> ego
    rz = Quaternion(axis=[0, 0, 1], angle=yaw).rotation_matrix
    return list(Quaternion(matrix=rz @ base).elements)


def write_tiny_dataset(root: Path, images: bool = True) -> Path:
    root = Path(root)
    tables: dict[str, list] = {k: [] for k in (
        "category", "attribute", "visibility", "instance", "sensor", "calibrated_sensor", "ego_pose", "log",
        "scene", "sample", "sample_data", "sample_annotation", "map")}  # fmt: skip
    tables["visibility"].append({"token": "4", "level": "v80-100", "description": "visible"})
    for name in ("vehicle.car", "movable_object.trafficcone", "human.pedestrian.adult", "animal"):
        tables["category"].append({"token": f"cat-{name}", "name": name, "description": name})
    tables["log"].append({"token": "log0", "logfile": "tiny", "vehicle": "v", "date_captured": "2026-01-01",
                          "location": LOCATION})  # fmt: skip
    tables["map"].append({"token": "map0", "log_tokens": ["log0"], "category": "semantic_prior",
                          "filename": "maps/tiny_mask.png"})  # fmt: skip
    (root / "maps" / "expansion").mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((20, 20), 255, np.uint8)).save(root / "maps" / "tiny_mask.png")

    channels = {"LIDAR_TOP": None, **CAMS}
    for ch, yaw in channels.items():
        tables["sensor"].append({"token": f"sen-{ch}", "channel": ch, "modality": "lidar" if yaw is None else "camera"})
        cs = {"token": f"cs-{ch}", "sensor_token": f"sen-{ch}", "translation": [0.9, 0.0, 1.8],
              "rotation": [1.0, 0.0, 0.0, 0.0], "camera_intrinsic": []}  # fmt: skip
        if yaw is not None:
            cs["translation"] = [1.5 + 0.5 * np.cos(yaw), 0.5 * np.sin(yaw), 1.5]
            cs["rotation"] = _camera_rotation(yaw)
            cs["camera_intrinsic"] = [[100.0, 0.0, IMG_W / 2], [0.0, 100.0, IMG_H / 2], [0.0, 0.0, 1.0]]
        tables["calibrated_sensor"].append(cs)

    agents = {  # instance -> (category, size wlh, position at time t in the road frame, annotated keyframes)
        "car1": ("vehicle.car", [1.9, 4.5, 1.6], lambda t: (10.0 + SPEED * t, 0.0, 0.8), range(0, 6)),
        "cone": ("movable_object.trafficcone", [0.4, 0.4, 0.8], lambda t: (8.0, 2.0, 0.4), range(N_KEYFRAMES)),
        "ped": ("human.pedestrian.adult", [0.6, 0.6, 1.7], lambda t: (5.0, 20.0, 0.9), range(N_KEYFRAMES)),
        "dog": ("animal", [0.3, 0.8, 0.5], lambda t: (6.0, 0.0, 0.3), range(N_KEYFRAMES)),
    }
    ann_tokens = {inst: [f"ann-{inst}-{k}" for k in ks] for inst, (_, _, _, ks) in agents.items()}
    for inst, (cat, _, _, _) in agents.items():
        toks = ann_tokens[inst]
        tables["instance"].append({"token": inst, "category_token": f"cat-{cat}", "nbr_annotations": len(toks),
                                   "first_annotation_token": toks[0], "last_annotation_token": toks[-1]})  # fmt: skip

    for k in range(N_KEYFRAMES):
        t = 0.5 * k
        ts = 1_000_000 + 500_000 * k
        tok = f"s{k:02d}"
        tables["sample"].append({"token": tok, "timestamp": ts, "scene_token": "scene0",
                                 "prev": f"s{k - 1:02d}" if k else "",
                                 "next": f"s{k + 1:02d}" if k < N_KEYFRAMES - 1 else ""})  # fmt: skip
        x, y, yaw = ego_local(t)
        trans, rot = to_global(x, y, yaw)
        tables["ego_pose"].append({"token": f"ep{k:02d}", "timestamp": ts, "translation": trans, "rotation": rot})
        for ch, cyaw in channels.items():
            fn = f"samples/{ch}/{tok}.jpg" if cyaw is not None else f"samples/{ch}/{tok}.pcd.bin"
            if cyaw is not None and images:
                (root / "samples" / ch).mkdir(parents=True, exist_ok=True)
                Image.fromarray(np.full((IMG_H, IMG_W, 3), 120, np.uint8)).save(root / fn)
            tables["sample_data"].append({
                "token": f"sd-{ch}-{k:02d}", "sample_token": tok, "ego_pose_token": f"ep{k:02d}",
                "calibrated_sensor_token": f"cs-{ch}", "timestamp": ts, "fileformat": "jpg" if cyaw is not None else "pcd",
                "is_key_frame": True, "height": IMG_H if cyaw is not None else 0, "width": IMG_W if cyaw is not None else 0,
                "filename": fn, "prev": f"sd-{ch}-{k - 1:02d}" if k else "",
                "next": f"sd-{ch}-{k + 1:02d}" if k < N_KEYFRAMES - 1 else ""})  # fmt: skip
        for inst, (_, size, pos, ks) in agents.items():
            if k not in ks:
                continue
            i = list(ks).index(k)
            ax, ay, az = pos(t)
            trans, rot = to_global(ax, ay)
            trans[2] = az
            toks = ann_tokens[inst]
            tables["sample_annotation"].append({
                "token": toks[i], "sample_token": tok, "instance_token": inst, "visibility_token": "4",
                "attribute_tokens": [], "translation": trans, "size": size, "rotation": rot,
                "prev": toks[i - 1] if i else "", "next": toks[i + 1] if i < len(toks) - 1 else "",
                "num_lidar_pts": 5, "num_radar_pts": 0})  # fmt: skip
    tables["scene"].append({"token": "scene0", "log_token": "log0", "nbr_samples": N_KEYFRAMES,
                            "first_sample_token": "s00", "last_sample_token": f"s{N_KEYFRAMES - 1:02d}",
                            "name": SCENE, "description": "tiny test scene"})  # fmt: skip
    (root / VERSION).mkdir(parents=True, exist_ok=True)
    for name, rows in tables.items():
        (root / VERSION / f"{name}.json").write_text(json.dumps(rows))
    _write_map(root)
    return root


def _write_map(root: Path) -> None:
    m: dict = {"version": "1.3", "canvas_edge": [3000.0, 3000.0]}
    for layer in ("polygon", "line", "node", "drivable_area", "road_segment", "road_block", "lane", "ped_crossing",
                  "walkway", "stop_line", "carpark_area", "road_divider", "lane_divider", "traffic_light",
                  "lane_connector"):  # fmt: skip
        m[layer] = []
    m["arcline_path_3"], m["connectivity"] = {}, {}

    def nodes(pts: list[tuple[float, float]], prefix: str) -> list[str]:
        toks = []
        for i, (x, y) in enumerate(pts):
            g, _ = to_global(x, y)
            m["node"].append({"token": f"{prefix}-n{i}", "x": g[0], "y": g[1]})
            toks.append(f"{prefix}-n{i}")
        return toks

    road = nodes([(-60, -4), (90, -4), (90, 4), (-60, 4)], "road")
    m["polygon"].append({"token": "poly-road", "exterior_node_tokens": road, "holes": []})
    m["road_segment"].append({"token": "rs0", "polygon_token": "poly-road", "is_intersection": False,
                              "drivable_area_token": "da0"})  # fmt: skip
    m["drivable_area"].append({"token": "da0", "polygon_tokens": ["poly-road"]})
    xing = nodes([(20, -4), (24, -4), (24, 4), (20, 4)], "xing")
    m["polygon"].append({"token": "poly-xing", "exterior_node_tokens": xing, "holes": []})
    m["ped_crossing"].append({"token": "pc0", "polygon_token": "poly-xing", "road_segment_token": "rs0"})
    div = nodes([(-60, 0), (15, 0), (90, 0)], "div")
    m["line"].append({"token": "line-div", "node_tokens": div})
    m["lane_divider"].append({"token": "ld0", "line_token": "line-div", "lane_divider_segments": []})
    (root / "maps" / "expansion" / f"{LOCATION}.json").write_text(json.dumps(m))
