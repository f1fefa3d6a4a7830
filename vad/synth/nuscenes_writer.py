"""Write simulated scenes as nuScenes v1.0 tables, sensor files and the generator's ground truth.

Tables: category, attribute, visibility, sensor, calibrated_sensor, ego_pose, log, scene, sample,
sample_data, sample_annotation, instance, map (all under DIR/<version>/). Sensor data exist at keyframes only
(2 Hz): six camera JPEGs and one LIDAR_TOP `.pcd.bin` per keyframe, every sample_data a keyframe with its own
ego_pose. Every non-ego agent is annotated at every keyframe of its scene, so each instance is one unbroken
prev/next chain and the devkit's `box_velocity` is defined everywhere.
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np

from vad.synth.agents import Agent
from vad.synth.camera_images import render_views
from vad.synth.checks import SceneCheck
from vad.synth.curve import wrap_angle
from vad.synth.lidar import lidar_sweep
from vad.synth.map_writer import write_json
from vad.synth.nuscenes_tables import (
    attribute_table,
    attribute_token,
    category_table,
    category_token,
    visibility_table,
)
from vad.synth.rig import Sensor
from vad.synth.scenario import ScenePlan
from vad.synth.simulate import SIM_DT, Trajectories
from vad.synth.tokens import make_token
from vad.synth.truth import TRUTH_FILE, SceneTracks, keyframe_truth

TABLES = ("category", "attribute", "visibility", "instance", "sensor", "calibrated_sensor", "ego_pose", "log",
          "scene", "sample", "sample_data", "sample_annotation", "map")
KEYFRAME_US = 500_000  # [us] 2 Hz
SCENE_SPACING_US = 60_000_000  # [us] between scene starts
BASE_TIMESTAMP_US = 1_600_000_000_000_000


def quat_from_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def pose_matrix(xyz, yaw: float) -> np.ndarray:
    from pyquaternion import Quaternion

    m = np.eye(4)
    m[:3, :3] = Quaternion(quat_from_yaw(yaw)).rotation_matrix
    m[:3, 3] = xyz
    return m


def _attributes(agent: Agent, speed: float) -> list[str]:
    c = agent.category
    if c.startswith("human.pedestrian"):
        return [attribute_token("pedestrian.moving" if speed > 0.3 else "pedestrian.standing")]
    if c in ("vehicle.bicycle", "vehicle.motorcycle"):
        return [attribute_token("cycle.with_rider")]
    if c.startswith("vehicle."):
        if agent.kind == "static":
            return [attribute_token("vehicle.stopped" if "stopped_vehicle" in agent.tags else "vehicle.parked")]
        return [attribute_token("vehicle.moving" if speed > 0.5 else "vehicle.stopped")]
    return []


class DatasetWriter:
    def __init__(self, root: FsPath, version: str, seed: int, sensors: list[Sensor], image_size, jpeg_quality: int):
        self.root, self.version, self.seed = root, version, seed
        self.sensors, self.image_size, self.jpeg_quality = sensors, tuple(image_size), jpeg_quality
        self.t: dict[str, list] = {name: [] for name in TABLES}
        self.t["category"] = category_table()
        self.t["attribute"] = attribute_table()
        self.t["visibility"] = visibility_table()
        self.sensor_token = {s.channel: make_token(seed, "sensor", s.channel) for s in sensors}
        self.t["sensor"] = [{"token": self.sensor_token[s.channel], "channel": s.channel, "modality": s.modality}
                            for s in sensors]
        self.truth_samples: dict[str, dict] = {}
        self.truth_scenes: dict[str, dict] = {}
        self.logs_by_location: dict[str, list[str]] = {}
        self.scene_names: list[str] = []

    def _tok(self, *parts) -> str:
        return make_token(self.seed, *parts)

    def add_scene(self, index: int, plan: ScenePlan, traj: Trajectories, n_keyframes: int, ground,
                  check: SceneCheck, attempts: int, lighting=None) -> int:
        from PIL import Image

        name = f"synth-{index:04d}"
        log_name = f"synth-s{self.seed}-{index:04d}"
        scene_tok, log_tok = self._tok(index, "scene"), self._tok(index, "log")
        self.scene_names.append(name)
        self.logs_by_location.setdefault(plan.location, []).append(log_tok)
        self.t["log"].append({"token": log_tok, "logfile": log_name, "vehicle": "synth-ego",
                              "date_captured": "2026-01-01", "location": plan.location})
        cs_tok = {}
        for s in self.sensors:
            cs_tok[s.channel] = self._tok(index, "calibrated_sensor", s.channel)
            self.t["calibrated_sensor"].append({
                "token": cs_tok[s.channel], "sensor_token": self.sensor_token[s.channel],
                "translation": list(s.translation), "rotation": list(s.rotation),
                "camera_intrinsic": [list(r) for r in s.intrinsic]})
        every = int(round(0.5 / SIM_DT))
        steps = [k * every for k in range(n_keyframes)]
        ego_i = next(i for i, a in enumerate(plan.agents) if a.ego)
        self._write_can_bus(name, traj, ego_i, steps[-1] + 1, BASE_TIMESTAMP_US + index * SCENE_SPACING_US)
        others = [i for i, a in enumerate(plan.agents) if not a.ego]
        agents = [plan.agents[i] for i in others]
        inst_tok = [self._tok(index, "instance", n) for n in range(len(others))]
        ann_tok = [[self._tok(index, "ann", n, k) for n in range(len(others))] for k in range(n_keyframes)]
        sample_tok = [self._tok(index, "sample", k) for k in range(n_keyframes)]
        ts = [BASE_TIMESTAMP_US + index * SCENE_SPACING_US + k * KEYFRAME_US for k in range(n_keyframes)]
        lwh = np.array([a.size for a in agents]).reshape(-1, 3)
        ego_xyz = np.zeros((n_keyframes, 3))
        ego_yaw = np.zeros(n_keyframes)
        axyz = np.zeros((n_keyframes, len(agents), 3))
        ayaw = np.zeros((n_keyframes, len(agents)))
        prev_sd = {s.channel: "" for s in self.sensors}
        sd_rows = {s.channel: [] for s in self.sensors}
        for k, step in enumerate(steps):
            ex, ey, eyaw = (float(v) for v in traj.pose[step, ego_i])
            ego_xyz[k], ego_yaw[k] = (ex, ey, 0.0), eyaw
            pose = traj.pose[step, others]
            axyz[k, :, :2] = pose[:, :2]
            axyz[k, :, 2] = lwh[:, 2] / 2
            ayaw[k] = pose[:, 2]
            self.t["sample"].append({"token": sample_tok[k], "timestamp": ts[k], "scene_token": scene_tok,
                                     "prev": sample_tok[k - 1] if k > 0 else "",
                                     "next": sample_tok[k + 1] if k < n_keyframes - 1 else ""})
            ego_to_world = pose_matrix(ego_xyz[k], eyaw)
            boxes = np.concatenate([axyz[k], lwh, ayaw[k][:, None]], axis=1)  # (N, 7) world
            images = render_views(ground, boxes, [a.category for a in agents], self.sensors, ego_to_world,
                                  self.image_size, instance_ids=inst_tok, lighting=lighting)
            counts = np.zeros(len(agents), dtype=np.int64)
            cam = 0
            for s in self.sensors:
                ch = s.channel
                ep_tok = self._tok(index, "ego_pose", k, ch)
                self.t["ego_pose"].append({"token": ep_tok, "timestamp": ts[k], "rotation": quat_from_yaw(eyaw),
                                           "translation": [ex, ey, 0.0]})
                if s.modality == "camera":
                    rel = f"samples/{ch}/{log_name}__{ch}__{ts[k]}.jpg"
                    path = self.root / rel
                    path.parent.mkdir(parents=True, exist_ok=True)
                    Image.fromarray(images[cam]).save(path, quality=self.jpeg_quality)
                    cam += 1
                    w, h, fmt = self.image_size[0], self.image_size[1], "jpg"
                else:
                    rel = f"samples/{ch}/{log_name}__{ch}__{ts[k]}.pcd.bin"
                    path = self.root / rel
                    path.parent.mkdir(parents=True, exist_ok=True)
                    world_to_lidar = np.linalg.inv(ego_to_world @ s.to_ego())
                    pts, counts = lidar_sweep(world_to_lidar, boxes)
                    pts.tofile(path)
                    w, h, fmt = 0, 0, "pcd"
                sd_tok = self._tok(index, "sample_data", k, ch)
                row = {"token": sd_tok, "sample_token": sample_tok[k], "ego_pose_token": ep_tok,
                       "calibrated_sensor_token": cs_tok[ch], "timestamp": ts[k], "fileformat": fmt,
                       "is_key_frame": True, "height": h, "width": w, "filename": rel, "prev": prev_sd[ch], "next": ""}
                if sd_rows[ch]:
                    sd_rows[ch][-1]["next"] = sd_tok
                sd_rows[ch].append(row)
                prev_sd[ch] = sd_tok
            for n, a in enumerate(agents):
                self.t["sample_annotation"].append({
                    "token": ann_tok[k][n], "sample_token": sample_tok[k], "instance_token": inst_tok[n],
                    "visibility_token": "4", "attribute_tokens": _attributes(a, float(traj.speed[step, others[n]])),
                    "translation": [float(v) for v in axyz[k, n]],
                    "size": [float(a.size[1]), float(a.size[0]), float(a.size[2])],  # nuScenes order: w, l, h
                    "rotation": quat_from_yaw(float(ayaw[k, n])),
                    "prev": ann_tok[k - 1][n] if k > 0 else "", "next": ann_tok[k + 1][n] if k < n_keyframes - 1 else "",
                    "num_lidar_pts": int(counts[n]), "num_radar_pts": 0})
        for ch in sd_rows:
            self.t["sample_data"].extend(sd_rows[ch])
        for n, a in enumerate(agents):
            self.t["instance"].append({"token": inst_tok[n], "category_token": category_token(a.category),
                                       "nbr_annotations": n_keyframes, "first_annotation_token": ann_tok[0][n],
                                       "last_annotation_token": ann_tok[-1][n]})
        self.t["scene"].append({"token": scene_tok, "log_token": log_tok, "nbr_samples": n_keyframes,
                                "first_sample_token": sample_tok[0], "last_sample_token": sample_tok[-1],
                                "name": name, "description": plan.description})
        tracks = SceneTracks(sample_tok, np.array(ts), ego_xyz, ego_yaw, axyz, ayaw,
                             lwh[:, [0, 1, 2]], [a.category for a in agents], inst_tok, ann_tok)
        hz_types = [h["type"] for h in plan.hazards]
        self.truth_samples.update(keyframe_truth(tracks, scene_tok, hz_types))
        hazards = []
        for h in plan.hazards:
            j = h["agent"]
            start = None
            if j is not None:
                keys = [f"{e}/{j}" for e in ("lane_change", "brake", "walk")]
                times = [traj.events[k] for k in keys if k in traj.events]
                start = min(times) if times else 0.0
            hazards.append({"type": h["type"], "instance_token": inst_tok[others.index(j)] if j is not None else None,
                            "start_time_s": start, "details": h["details"]})
        self.truth_scenes[scene_tok] = {
            "name": name, "description": plan.description, "location": plan.location, "tile": plan.tile.kind,
            "route": plan.route, "hazards": hazards, "sample_tokens": sample_tok,
            "checks": {"ego_collisions": check.ego_collisions, "ego_off_road": check.ego_off_road,
                       "agent_collisions": check.agent_collisions, "attempts": attempts},
        }
        return n_keyframes

    def _write_can_bus(self, name: str, traj: Trajectories, ego_i: int, steps: int, t0_us: int) -> None:
        """`can_bus/{name}_pose.json`: the ego's state at every simulation step (10 Hz), in the CAN bus
        expansion's `pose` format (vel, accel, rotation_rate in the ego frame), as the vehicle would measure
        it: speed now, acceleration and yaw rate over the last step (causal; zero at the first step)."""
        pose, speed = traj.pose[:steps, ego_i], traj.speed[:steps, ego_i]
        yaw_rate = np.zeros(steps)
        accel = np.zeros(steps)
        if steps > 1:
            yaw_rate[1:] = wrap_angle(np.diff(pose[:, 2]))
            yaw_rate[1:] /= SIM_DT
            accel[1:] = np.diff(speed) / SIM_DT
        msgs = [{"utime": t0_us + int(round(k * SIM_DT * 1e6)), "pos": [float(pose[k, 0]), float(pose[k, 1]), 0.0],
                 "orientation": quat_from_yaw(float(pose[k, 2])), "vel": [float(speed[k]), 0.0, 0.0],
                 "accel": [float(accel[k]), float(speed[k] * yaw_rate[k]), 0.0],
                 "rotation_rate": [0.0, 0.0, float(yaw_rate[k])]} for k in range(steps)]
        write_json(msgs, self.root / "can_bus" / f"{name}_pose.json")

    PER_SCENE = ("instance", "calibrated_sensor", "ego_pose", "log", "scene", "sample", "sample_data",
                 "sample_annotation")

    def scene_part(self) -> dict:
        """What `add_scene` gathered, to merge into another writer (scenes written in worker processes)."""
        return {"tables": {k: self.t[k] for k in self.PER_SCENE}, "truth_samples": self.truth_samples,
                "truth_scenes": self.truth_scenes, "logs": self.logs_by_location, "names": self.scene_names}

    def merge(self, part: dict) -> None:
        for k, rows in part["tables"].items():
            self.t[k].extend(rows)
        self.truth_samples.update(part["truth_samples"])
        self.truth_scenes.update(part["truth_scenes"])
        for loc, logs in part["logs"].items():
            self.logs_by_location.setdefault(loc, []).extend(logs)
        self.scene_names.extend(part["names"])

    def finish(self, maps_truth: dict, splits: dict[str, list[str]], truth_meta: dict) -> None:
        """`maps_truth` (location -> map truth) names every location whose map is written: each gets a map
        record, listing the logs of its scenes (none where no scene uses it)."""
        for loc in maps_truth:
            tok = make_token(self.seed, "map-record", loc)
            self.t["map"].append({"token": tok, "log_tokens": self.logs_by_location.get(loc, []),
                                  "category": "semantic_prior",
                                  "filename": f"maps/{tok}.png"})
        table_dir = self.root / self.version
        for name in TABLES:
            write_json(self.t[name], table_dir / f"{name}.json")
        write_json(splits, table_dir / "splits.json")
        write_json({**truth_meta, "samples": self.truth_samples, "scenes": self.truth_scenes, "maps": maps_truth},
                   self.root / TRUTH_FILE)

    def map_filename(self, location: str) -> str:
        return f"maps/{make_token(self.seed, 'map-record', location)}.png"
