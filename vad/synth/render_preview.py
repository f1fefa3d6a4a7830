"""A fixed demo street and a six-camera preview PNG, to look at the renderer's output (and time it).

`render_preview("/tmp/preview.png")` paints a four-lane road with a T-junction, a zebra crossing and one agent
of every class around an ego car, renders the six nuScenes-like cameras and writes them as a 3 x 2 grid
(front-left, front, front-right / back-left, back, back-right). The rig here is only an approximation of
the nuScenes one, for previews and benchmarks; datasets use the synthetic world's own calibration.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vad.synth.ground import GroundRaster, rasterize_ground


@dataclass(frozen=True, eq=False)
class PreviewCamera:
    name: str
    K: np.ndarray  # (3, 3) intrinsics at the preview image size
    cam_to_ego: np.ndarray  # (4, 4) nuScenes camera frame (x right, y down, z forward) -> ego (x fwd, z up)


# (name, yaw of the optical axis in the ego frame [deg], mount position in the ego frame [m], focal [px@1600])
_RIG = (
    ("CAM_FRONT_LEFT", 55.0, (1.5, 0.5, 1.55), 1260.0),
    ("CAM_FRONT", 0.0, (1.7, 0.0, 1.55), 1266.0),
    ("CAM_FRONT_RIGHT", -55.0, (1.5, -0.5, 1.55), 1260.0),
    ("CAM_BACK_LEFT", 110.0, (1.0, 0.5, 1.55), 1256.0),
    ("CAM_BACK", 180.0, (0.0, 0.0, 1.55), 800.0),
    ("CAM_BACK_RIGHT", -110.0, (1.0, -0.5, 1.55), 1256.0),
)


def camera_to_ego(yaw: float, position: tuple[float, float, float], pitch: float = 0.0) -> np.ndarray:
    """(4, 4) camera-to-ego transform of a camera looking along `yaw` [rad] (ego frame), tilted down by `pitch`."""
    c, s = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    forward = np.array([c * cp, s * cp, -sp])
    right = np.array([s, -c, 0.0])
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, forward], axis=1)
    T[:3, 3] = position
    return T


def preview_rig(width: int = 320, height: int = 180) -> list[PreviewCamera]:
    """Six cameras shaped like the nuScenes rig (1600 x 900 focal lengths scaled to `width` x `height`)."""
    cams = []
    for name, yaw_deg, pos, f1600 in _RIG:
        sx, sy = width / 1600.0, height / 900.0
        K = np.array([[f1600 * sx, 0.0, 800.0 * sx], [0.0, f1600 * sy, 450.0 * sy], [0.0, 0.0, 1.0]])
        cams.append(PreviewCamera(name, K, camera_to_ego(np.deg2rad(yaw_deg), pos)))
    return cams


def pose_matrix(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """(4, 4) ego-to-world transform of a planar pose."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def demo_ground(seed: int = 0) -> GroundRaster:
    """A 4-lane east-west road (y in [-7, 7]) with a road going north at x = 40 and a crossing at x = 22."""
    main = np.array([[-80.0, -7.0], [120.0, -7.0], [120.0, 7.0], [-80.0, 7.0]])
    side = np.array([[33.0, 6.0], [47.0, 6.0], [47.0, 90.0], [33.0, 90.0]])
    crossing = np.array([[20.0, -7.0], [24.0, -7.0], [24.0, 7.0], [20.0, 7.0]])
    xs = np.linspace(-80.0, 120.0, 41)
    marks = [
        (np.stack([xs, np.full_like(xs, 0.0)], 1), "solid_yellow"),
        (np.stack([xs, np.full_like(xs, 3.5)], 1), "dashed_white"),
        (np.stack([xs, np.full_like(xs, -3.5)], 1), "dashed_white"),
        (np.array([[-80.0, -6.7], [120.0, -6.7]]), "solid_white"),
        (np.array([[-80.0, 6.7], [33.3, 6.7]]), "solid_white"),
        (np.array([[46.7, 6.7], [120.0, 6.7]]), "solid_white"),
        (np.array([[40.0, 9.0], [40.0, 90.0]]), "solid_yellow"),
        (np.array([[33.3, 7.0], [33.3, 90.0]]), "solid_white"),
        (np.array([[46.7, 7.0], [46.7, 90.0]]), "solid_white"),
    ]
    return rasterize_ground([main, side], [crossing], marks, (-90.0, -40.0, 130.0, 100.0), seed=seed)


def demo_agents() -> tuple[np.ndarray, list[str]]:
    """(N, 7) world boxes x, y, z, l, w, h, yaw and their nuScenes categories: one of every class and more."""
    rows = [
        ((14.0, -1.8, 0.8, 4.5, 1.9, 1.6, 0.0), "vehicle.car"),
        ((26.0, 1.8, 0.8, 4.4, 1.8, 1.5, np.pi), "vehicle.car"),
        ((38.0, -5.2, 1.5, 8.0, 2.5, 3.0, 0.0), "vehicle.truck"),
        ((-16.0, -1.8, 1.6, 11.0, 2.8, 3.2, 0.0), "vehicle.bus.rigid"),
        ((-12.0, 5.2, 0.8, 4.6, 1.9, 1.6, np.pi), "vehicle.car"),
        ((22.0, -4.5, 0.87, 0.7, 0.7, 1.75, np.pi / 2), "human.pedestrian.adult"),
        ((21.5, 3.2, 0.85, 0.7, 0.6, 1.7, -np.pi / 2), "human.pedestrian.adult"),
        ((9.0, -8.6, 0.5, 0.45, 0.45, 0.9, 0.0), "movable_object.trafficcone"),
        ((11.0, -8.6, 0.5, 0.45, 0.45, 0.9, 0.0), "movable_object.trafficcone"),
        ((5.0, 8.6, 0.5, 2.4, 0.6, 1.0, 0.0), "movable_object.barrier"),
        ((8.0, 8.6, 0.5, 2.4, 0.6, 1.0, 0.0), "movable_object.barrier"),
        ((30.0, 5.6, 0.85, 1.8, 0.6, 1.7, np.pi), "vehicle.bicycle"),
        ((-6.0, -5.0, 0.75, 2.1, 0.8, 1.5, 0.0), "vehicle.motorcycle"),
        ((40.0, 30.0, 1.6, 6.5, 2.8, 3.2, -np.pi / 2), "vehicle.construction"),
        ((-30.0, 1.8, 1.9, 12.0, 2.6, 3.8, np.pi), "vehicle.trailer"),
        ((50.0, -1.8, 0.8, 4.5, 1.9, 1.6, 0.0), "vehicle.car"),
    ]
    return np.array([r[0] for r in rows], dtype=np.float64), [r[1] for r in rows]


def render_preview(
    path: str | os.PathLike, width: int = 320, height: int = 180, seed: int = 0, lighting=None
) -> np.ndarray:
    """Render the demo street from an ego at the origin; write the 3 x 2 camera grid to `path` (PNG).

    lighting: a `vad.synth.render.Lighting` (default: the renderer's). Returns the grid (2H, 3W, 3) uint8.
    """
    from PIL import Image

    from vad.synth.render import DEFAULT_LIGHTING, render_camera

    ground = demo_ground(seed)
    boxes, classes = demo_agents()
    ego = pose_matrix(0.0, -1.8, 0.0)
    tiles = []
    for cam in preview_rig(width, height):
        tiles.append(
            render_camera(
                ground,
                boxes,
                classes,
                cam.K,
                ego @ cam.cam_to_ego,
                width,
                height,
                instance_ids=list(range(len(classes))),
                lighting=DEFAULT_LIGHTING if lighting is None else lighting,
            )
        )
    grid = np.concatenate([np.concatenate(tiles[:3], axis=1), np.concatenate(tiles[3:], axis=1)], axis=0)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(grid).save(tmp, format="PNG")
    os.replace(tmp, path)
    return grid
