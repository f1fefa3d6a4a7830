"""Geometry on the real scene-0061 keyframe: our projection vs the devkit's view_points, box conversion, overlay."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "nuscenes-frame-scene0061"
INFO = DATA / "n015-2018-07-24-11-22-45+0800.pkl"

pytestmark = [
    pytest.mark.real_data,
    pytest.mark.skipif(not INFO.is_file(), reason=f"real keyframe not available at {DATA}"),
]


@pytest.fixture(scope="module")
def keyframe():
    from vad.data.mmdet3d_info import load_info_keyframe

    return load_info_keyframe(INFO)


def _devkit_corners_lidar(box7):
    from nuscenes.utils.data_classes import Box as DevkitBox
    from pyquaternion import Quaternion

    x, y, z, length, w, h, yaw = box7
    return DevkitBox([x, y, z], [w, length, h], Quaternion(axis=[0, 0, 1], angle=yaw)).corners()  # (3, 8)


def test_keyframe_has_69_boxes_and_six_cameras(keyframe):
    assert keyframe.boxes.shape == (69, 9)
    assert sorted(keyframe.camera_names) == sorted(
        ["CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_FRONT_LEFT", "CAM_BACK", "CAM_BACK_LEFT", "CAM_BACK_RIGHT"]
    )


def test_projection_matches_devkit_view_points_for_every_corner(keyframe):
    """Every corner of every box, through every camera: ego-frame projection == devkit lidar->cam->view_points."""
    from nuscenes.utils.geometry_utils import view_points

    from vad.data.projection import ego_to_image, project
    from vad.data.scenarionet import safe_load_pickle
    from vad.data.transforms import apply

    info = safe_load_pickle(INFO)["data_list"][0]
    e2i = ego_to_image(keyframe.intrinsics, keyframe.cam_to_ego)
    checked = 0
    for c, name in enumerate(keyframe.camera_names):
        l2c = np.asarray(info["images"][name]["lidar2cam"])
        for box7 in keyframe.boxes_lidar:
            corners_lidar = _devkit_corners_lidar(box7)  # (3, 8)
            corners_cam = l2c[:3, :3] @ corners_lidar + l2c[:3, 3:4]
            ref = view_points(corners_cam, keyframe.intrinsics[c], normalize=True)[:2].T  # (8, 2)
            uv, depth = project(e2i[c], apply(keyframe.lidar_to_ego, corners_lidar.T))
            np.testing.assert_allclose(depth, corners_cam[2], atol=1e-6)
            front = corners_cam[2] > 0.1
            np.testing.assert_allclose(uv[front], ref[front], rtol=1e-6, atol=1e-3)
            checked += int(front.sum())
    assert checked > 8 * 69  # each box is in front of at least one camera


def test_box_conversion_to_ego_frame_matches_devkit_corners(keyframe):
    """Our (x, y, z, l, w, h, yaw) in the ego frame gives the devkit's corners moved by lidar2ego (tilt < 3 cm/m)."""
    from vad.data.projection import box_corners
    from vad.data.transforms import apply

    ours = box_corners(keyframe.boxes)  # (69, 8, 3)
    for a, box7 in enumerate(keyframe.boxes_lidar):
        ref = apply(keyframe.lidar_to_ego, _devkit_corners_lidar(box7).T)
        half_diag = 0.5 * np.linalg.norm(box7[3:6])
        assert np.abs(ours[a] - ref).max() <= 0.03 * half_diag + 1e-6


def test_ego_frame_convention_lidar_forward_is_ego_x(keyframe):
    """LiDAR y (forward) is ego x: the truck ahead of the ego (lidar y > 0, |x| small) has ego x > 0, |y| small."""
    ahead = (keyframe.boxes_lidar[:, 1] > 5) & (np.abs(keyframe.boxes_lidar[:, 0]) < 3)
    assert ahead.any()
    assert np.all(keyframe.boxes[ahead, 0] > 5)
    assert np.all(np.abs(keyframe.boxes[ahead, 1]) < 4)


def test_overlay_png_is_written(keyframe, tmp_path):
    from PIL import Image

    from vad.data.overlay import draw_boxes_overlay
    from vad.data.projection import ego_to_image

    e2i = ego_to_image(keyframe.intrinsics, keyframe.cam_to_ego)
    out = draw_boxes_overlay(
        keyframe.image_paths, keyframe.camera_names, e2i, keyframe.boxes, keyframe.labels, tmp_path / "o.png", 320
    )
    img = np.asarray(Image.open(out))
    assert img.shape == (2 * 180, 3 * 320, 3)
    plain = np.asarray(Image.open(keyframe.image_paths[0]).convert("RGB").resize((320, 180)))
    assert img.std() > 10 and plain.shape == (180, 320, 3)
