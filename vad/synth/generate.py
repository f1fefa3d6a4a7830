"""`generate_dataset`: the whole synthetic nuScenes-format dataset, written atomically into one folder.

Scenes are planned, simulated and checked (redrawn while the ego collides or leaves the road), then written
with their maps, images, point clouds, split definition and ground truth. Everything is built in a sibling
folder `.<name>.partial-<pid>` and renamed into place at the end, so an interrupted run never leaves a
dataset that looks complete.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from vad.synth.config import SynthConfig

OFFICIAL_VERSIONS = ("v1.0-mini", "v1.0-trainval", "v1.0-test")
SIM_STEPS_PER_KEYFRAME = 5
MIN_IMAGE_SIDE, MAX_IMAGE_SIDE = 16, 4096  # [px] camera image width and height


@dataclass(frozen=True)
class SynthSummary:
    out_dir: str
    version: str
    scenes: int
    keyframes: int  # samples written (all scenes)
    images: int  # camera JPEGs written
    annotations: int
    locations: tuple[str, ...]
    redraws: int  # scenes drawn again because the ego collided or left the road
    unsafe_scenes: int  # scenes whose ego still collides or leaves the road after max_attempts draws (see truth)
    seconds: float  # wall time


VERSION_PATTERN = r"v1\.0-[A-Za-z0-9_.-]+"  # the same rule as the converter's (vad.data.splits)


def check_version(version: str) -> None:
    import re

    if not re.fullmatch(VERSION_PATTERN, version) or version in OFFICIAL_VERSIONS:
        raise ValueError(
            f"invalid dataset version {version!r}: use 'v1.0-<name>' (default 'v1.0-synth'); the official "
            f"releases {OFFICIAL_VERSIONS} are not allowed, their split lists name real scenes"
        )


def check_config(cfg: SynthConfig) -> None:
    check_version(cfg.version)
    if cfg.scenes < 1:
        raise ValueError(f"synth.scenes must be >= 1, got {cfg.scenes}")
    if cfg.seed < 0:
        raise ValueError(f"synth.seed must be >= 0, got {cfg.seed}")
    w, h = cfg.image_size
    if not (MIN_IMAGE_SIDE <= w <= MAX_IMAGE_SIDE and MIN_IMAGE_SIDE <= h <= MAX_IMAGE_SIDE):
        raise ValueError(f"synth.image_size must be {MIN_IMAGE_SIDE}..{MAX_IMAGE_SIDE} px on each side (W H), "
                         f"got {cfg.image_size}")
    if cfg.scene_seconds < 1.0:
        raise ValueError(f"synth.scene_seconds must be >= 1, got {cfg.scene_seconds}")
    if cfg.tile_size < 200.0:
        raise ValueError(f"synth.tile_size must be >= 200 m, got {cfg.tile_size}")
    if cfg.scenes_per_location < 1 or cfg.val_every < 2 or cfg.max_attempts < 1 or cfg.workers < 1:
        raise ValueError(
            "synth.scenes_per_location >= 1, synth.val_every >= 2, synth.max_attempts >= 1 and synth.workers >= 1 "
            f"are required, got {cfg.scenes_per_location}, {cfg.val_every}, {cfg.max_attempts}, {cfg.workers}"
        )


def scene_locations(cfg: SynthConfig) -> list[str]:
    from vad.synth.world import LOCATIONS

    n_loc = min(len(LOCATIONS), max(1, math.ceil(cfg.scenes / cfg.scenes_per_location)))
    return [LOCATIONS[i % n_loc] for i in range(cfg.scenes)]


def split_scenes(names: list[str], val_every: int) -> dict[str, list[str]]:
    """train / val scene names: every val_every-th scene is val; two or more scenes always give both splits."""
    val = [n for i, n in enumerate(names) if i % val_every == val_every - 1]
    if len(names) >= 2 and not val:
        val = [names[-1]]
    return {"train": [n for n in names if n not in val], "val": val}


def simulate_scene(loc, index: int, cfg: SynthConfig):
    """(plan, trajectories, check, attempts) of scene `index`: the first safe draw, else the least bad one."""
    from vad.synth.checks import check_scene
    from vad.synth.scenario import plan_scene
    from vad.synth.simulate import Simulator

    n_key = max(int(round(cfg.scene_seconds * 2)), 1)
    steps = SIM_STEPS_PER_KEYFRAME * (n_key - 1) + 1
    best = None
    for attempt in range(cfg.max_attempts):
        rng = np.random.default_rng([cfg.seed, index, attempt])
        plan = plan_scene(loc, index, rng)
        traj = Simulator(plan.agents, plan.conflicts).run(steps)
        check = check_scene(plan.agents, traj, plan.tile.drivable())
        score = (check.ego_collisions + check.ego_off_road, check.agent_collisions)
        if best is None or score < best[0]:
            best = (score, plan, traj, check, attempt + 1)
        if score == (0, 0):
            break
    _, plan, traj, check, attempts = best
    return plan, traj, check, attempts


def _maps_truth(loc) -> dict:
    from vad.synth.map_writer import _shapely_polys

    dividers, crossings, boundaries = [], [], []
    for tile in loc.tiles.values():
        dividers += [pts.tolist() for pts, _ in tile.road_dividers + tile.lane_dividers]
        crossings += [poly.tolist() for poly, _, _ in tile.crossings]
        for p in _shapely_polys(tile.drivable()):
            boundaries.append(np.asarray(p.exterior.coords).tolist())
            boundaries += [np.asarray(r.coords).tolist() for r in p.interiors]
    return {"dividers": dividers, "ped_crossings": crossings, "boundaries": boundaries}


_LOCATIONS_CACHE: dict = {}


def _scene_job(job, locations: dict | None = None):
    """Simulate, render and write scene `index` into `root`; returns (records, keyframes, attempts)."""
    from vad.synth.camera_images import scene_ground, scene_lighting
    from vad.synth.nuscenes_writer import DatasetWriter
    from vad.synth.rig import rig
    from vad.synth.world import build_location

    root, cfg, index, location = job
    if locations is None:  # in a worker process: build (once) the map of this location
        key = (location, cfg.seed, cfg.tile_size)
        if key not in _LOCATIONS_CACHE:
            _LOCATIONS_CACHE[key] = build_location(location, cfg.seed, cfg.tile_size)
        loc = _LOCATIONS_CACHE[key]
    else:
        loc = locations[location]
    plan, traj, check, attempts = simulate_scene(loc, index, cfg)
    ego_xy = traj.pose[:, 0, :2]
    half, m = cfg.tile_size / 2, cfg.ground_margin
    cx, cy = plan.tile.centre
    bounds = (max(ego_xy[:, 0].min() - m, cx - half), max(ego_xy[:, 1].min() - m, cy - half),
              min(ego_xy[:, 0].max() + m, cx + half), min(ego_xy[:, 1].max() + m, cy + half))
    scene_seed = cfg.seed * 1000 + index
    ground = scene_ground(plan.tile, bounds, scene_seed, cfg.ground_resolution)
    writer = DatasetWriter(root, cfg.version, cfg.seed, rig(cfg.image_size), cfg.image_size, cfg.jpeg_quality)
    n_key = writer.add_scene(index, plan, traj, max(int(round(cfg.scene_seconds * 2)), 1), ground, check, attempts,
                             lighting=scene_lighting(scene_seed))
    return writer.scene_part(), n_key, attempts, check.ok


def generate_dataset(out_dir: str | os.PathLike, cfg: SynthConfig, progress: bool = False,
                     overwrite: bool = False) -> SynthSummary:
    """Write the dataset of `cfg` into `out_dir`: a new or empty folder, or with `overwrite` an earlier
    dataset of this generator (it holds TRUTH_FILE), replaced once the new one is complete; never the current
    folder, the repository or a folder above them, nor a file (FileExistsError before any work)."""
    from tqdm import tqdm

    from vad.data.records_output import protected_folder_problem
    from vad.synth.map_writer import build_map_json, write_json, write_mask
    from vad.synth.nuscenes_writer import DatasetWriter
    from vad.synth.rig import rig
    from vad.synth.truth import TRUTH_FILE, TRUTH_FORMAT_VERSION
    from vad.synth.world import build_location

    check_config(cfg)
    t0 = time.time()
    out = FsPath(out_dir).resolve()  # the temporary sibling is named after the last component ('.' has none)
    problem = protected_folder_problem("--out", out_dir)
    if problem:
        raise FileExistsError(problem)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out_dir} is a file, not a folder: choose another --out")
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise FileExistsError(f"{out} exists and is not an empty folder: choose another --out or pass --overwrite")
        if not (out / TRUTH_FILE).is_file():
            raise FileExistsError(f"--out {out_dir}: holds files but is not a dataset of `vad data synth` (no "
                                  f"{TRUTH_FILE}); not replaced, even with --overwrite: choose another output folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        from vad.synth.world import LOCATIONS

        locs_of_scene = scene_locations(cfg)
        # every official location gets its map, as in real nuScenes (the devkit's prediction rasterizer opens all
        # four); a location's map depends only on the seed, whichever scenes use it
        all_maps = {name: build_location(name, cfg.seed, cfg.tile_size) for name in LOCATIONS}
        locations = {name: all_maps[name] for name in dict.fromkeys(locs_of_scene)}
        writer = DatasetWriter(tmp, cfg.version, cfg.seed, rig(cfg.image_size), cfg.image_size, cfg.jpeg_quality)
        keyframes = redraws = unsafe = 0
        jobs = [(tmp, cfg, i, locs_of_scene[i]) for i in range(cfg.scenes)]
        workers = max(1, min(cfg.workers, cfg.scenes))
        bar = tqdm(total=cfg.scenes, desc="synth scenes", unit="scene", disable=not progress)
        if workers == 1:
            parts = (_scene_job(job, locations) for job in jobs)
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            # fork (where there is one): workers start at once and need no importable __main__
            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            pool = ProcessPoolExecutor(workers, mp_context=mp.get_context(method))
            parts = pool.map(_scene_job, jobs, chunksize=1)
        try:
            for part, n_key, attempts, safe in parts:  # in scene order, whatever the number of workers
                writer.merge(part)
                keyframes += n_key
                redraws += attempts - 1
                unsafe += not safe
                bar.update(1)
                bar.set_postfix(keyframes=keyframes)
        finally:
            if workers > 1:
                pool.shutdown(cancel_futures=True)
        bar.close()
        for name, loc in all_maps.items():
            write_json(build_map_json(loc, cfg.seed), tmp / "maps" / "expansion" / f"{name}.json")
            write_mask(loc, tmp / writer.map_filename(name))
        meta = {
            "format_version": TRUTH_FORMAT_VERSION, "version": cfg.version, "seed": cfg.seed,
            "frame": "t0 ego frame: rear-axle origin, x forward, y left, z up; yaw counter-clockwise from +x",
            "image_size": list(cfg.image_size),
        }
        writer.finish({name: _maps_truth(loc) for name, loc in all_maps.items()},
                      split_scenes(writer.scene_names, cfg.val_every), meta)
        if out.exists():
            trash = out.parent / f".{out.name}.old-{os.getpid()}"
            os.replace(out, trash)
            os.replace(tmp, out)
            shutil.rmtree(trash)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return SynthSummary(str(out), cfg.version, cfg.scenes, keyframes, keyframes * 6,
                        len(writer.t["sample_annotation"]), tuple(locations), redraws, unsafe,
                        time.time() - t0)
