"""Settings of the synthetic nuScenes-format world (`vad data synth`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SynthConfig:
    scenes: int = 10
    seed: int = 0
    image_size: tuple[int, int] = (320, 180)  # (W, H) [px] of the rendered camera JPEGs
    scene_seconds: float = 20.0  # [s] length of one scene, nuScenes-like (2 Hz keyframes: 40 per scene)
    version: str = "v1.0-synth"  # table folder name; any "v1.0-<name>" except the official releases
    tile_size: float = 280.0  # [m] side of one map tile (each location map holds 2 x 2 tiles)
    scenes_per_location: int = 6  # scenes share a location's map; more scenes spread over more locations
    val_every: int = 5  # every val_every-th scene (index % val_every == val_every - 1) goes to the val split
    max_attempts: int = 6  # redraws of a scene whose ego collides or leaves the road
    jpeg_quality: int = 90
    ground_resolution: float = 0.1  # [m/px] of the ground raster the renderer samples
    ground_margin: float = 70.0  # [m] ground raster extent around the ego's route
    workers: int = 1  # processes writing scenes in parallel (the output does not depend on it)
