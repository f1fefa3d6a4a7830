"""The renderer with the real nuScenes rig: scene-0061's six calibrations and its 69 GT boxes.

Every box drawn lies inside the devkit's `view_points` projection of its corners, in every camera; a
side-by-side PNG (real photo above, render below) can be written for a person to compare.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "nuscenes-frame-scene0061"
INFO = DATA / "n015-2018-07-24-11-22-45+0800.pkl"

pytestmark = [
    pytest.mark.real_data,
    pytest.mark.skipif(not INFO.is_file(), reason=f"real keyframe not available at {DATA}"),
]

SCALE = 0.25  # 1600 x 900 -> 400 x 225


@pytest.fixture(scope="module")
def scene():
    from vad.conventions import DETECTION_CLASSES
    from vad.data.mmdet3d_info import load_info_keyframe
    from vad.synth.ground import rasterize_ground
    from vad.synth.render import render_layers

    kf = load_info_keyframe(INFO)
    classes = [DETECTION_CLASSES[k] if k >= 0 else "other" for k in kf.labels]
    boxes = kf.boxes[:, :7]  # t0 ego frame, used as the world
    road = np.array([[-60.0, -8.0], [60.0, -8.0], [60.0, 8.0], [-60.0, 8.0]])
    ground = rasterize_ground([road], [], [], (-70.0, -70.0, 70.0, 70.0), 0.2)
    views = []
    for name, K, T in zip(kf.camera_names, kf.intrinsics, kf.cam_to_ego, strict=True):
        Ks = np.diag([SCALE, SCALE, 1.0]) @ K
        views.append((name, Ks, T, render_layers(ground, boxes, classes, Ks, T, 400, 225, shadows=False)))
    return kf, boxes, views


def test_every_drawn_box_is_inside_its_projected_corners(scene):
    from nuscenes.utils.geometry_utils import view_points

    kf, boxes, views = scene
    checked = 0
    for name, K, T, layers in views:
        world_to_cam = np.linalg.inv(T)
        for i, box in enumerate(boxes):
            rows, cols = np.nonzero(layers.agent == i)
            x, y, z, ln, w, h, yaw = box
            sx = np.array([1, 1, -1, -1, 1, 1, -1, -1]) * ln / 2
            sy = np.array([1, -1, -1, 1, 1, -1, -1, 1]) * w / 2
            sz = np.array([1, 1, 1, 1, -1, -1, -1, -1]) * h / 2
            c, s = np.cos(yaw), np.sin(yaw)
            corners = np.stack([x + c * sx - s * sy, y + s * sx + c * sy, z + sz])  # (3, 8)
            cam = world_to_cam[:3, :3] @ corners + world_to_cam[:3, 3:4]
            if rows.size == 0:
                continue
            assert cam[2].max() > 0, (name, i)  # only boxes in front of the camera are drawn
            if cam[2].min() <= 0.1:
                continue  # straddles the camera plane: its projected rectangle is unbounded
            uv = view_points(cam, K, normalize=True)[:2]
            assert cols.min() >= np.floor(uv[0].min()) and cols.max() <= np.ceil(uv[0].max()), (name, i)
            assert rows.min() >= np.floor(uv[1].min()) and rows.max() <= np.ceil(uv[1].max()), (name, i)
            checked += 1
    assert checked >= 40  # most of the 69 boxes appear in some camera


def test_write_side_by_side_png_when_asked(scene, tmp_path):
    """Set VAD_RENDER_PREVIEW=path.png to keep the comparison image (real above, rendered below)."""
    from PIL import Image

    kf, _, views = scene
    tiles_real, tiles_render = [], []
    for (_, _, _, layers), path in zip(views, kf.image_paths, strict=True):
        tiles_real.append(np.asarray(Image.open(path).convert("RGB").resize((400, 225))))
        tiles_render.append(layers.image)
    grid = np.concatenate([np.concatenate(tiles_real, 1), np.concatenate(tiles_render, 1)], 0)
    assert grid.shape == (450, 2400, 3)
    out = Path(os.environ.get("VAD_RENDER_PREVIEW", tmp_path / "real_vs_render.png"))
    Image.fromarray(grid).save(out)
    assert out.stat().st_size > 10_000
