"""The synthetic LIDAR_TOP sweep: `num_lidar_pts` is what the devkit counts in each box of the written points."""

from __future__ import annotations

import numpy as np
import pytest

from vad.synth.agents import CATEGORY_SIZES
from vad.synth.lidar import LIDAR_RANGE, lidar_sweep
from vad.synth.nuscenes_writer import pose_matrix
from vad.synth.rig import rig


@pytest.mark.parametrize("ego_yaw", [0.0, 0.7, -2.9])
def test_counts_equal_the_devkits_points_in_box(ego_yaw):
    from nuscenes.utils.data_classes import Box
    from nuscenes.utils.geometry_utils import points_in_box
    from pyquaternion import Quaternion

    rng = np.random.default_rng(3)
    lidar = next(s for s in rig((320, 180)) if s.modality == "lidar")
    ego_xy = np.array([231.7, 118.4])
    world_to_lidar = np.linalg.inv(pose_matrix([*ego_xy, 0.0], ego_yaw) @ lidar.to_ego())
    sizes = list(CATEGORY_SIZES.values())
    boxes = []
    for k in range(40):  # on and between the ground rings, some beyond the lidar's range
        length, w, h = sizes[k % len(sizes)]
        r, az = rng.uniform(3.0, LIDAR_RANGE + 15.0), rng.uniform(-np.pi, np.pi)
        boxes.append([ego_xy[0] + r * np.cos(az), ego_xy[1] + r * np.sin(az), h / 2, length, w, h,
                      rng.uniform(-np.pi, np.pi)])
    boxes.append([ego_xy[0] + 8.0, ego_xy[1], 0.85, 4.6, 1.95, 1.7, 0.3])  # a pedestrian touching a car
    boxes.append([ego_xy[0] + 8.0, ego_xy[1] + 1.1, 0.875, 0.73, 0.67, 1.75, 0.0])
    boxes.append([ego_xy[0] - 100.0, ego_xy[1], 0.85, 4.6, 1.95, 1.7, 0.0])  # far beyond the range
    boxes = np.array(boxes)
    pts, counts = lidar_sweep(world_to_lidar, boxes)
    assert pts.dtype == np.float32 and pts.shape[1] == 5
    xyz = pts[:, :3].T  # what LidarPointCloud.from_file reads
    for (x, y, z, length, w, h, yaw), n in zip(boxes, counts, strict=True):
        b = Box([x, y, z], [w, length, h], Quaternion(axis=[0, 0, 1], angle=yaw))
        b.rotate(Quaternion(matrix=world_to_lidar[:3, :3]))
        b.translate(world_to_lidar[:3, 3])
        assert int(points_in_box(b, xyz).sum()) == n
        if np.hypot(x - ego_xy[0], y - ego_xy[1]) <= LIDAR_RANGE:
            assert n > 0
    assert counts[-1] == 0 and counts[-2] > 36  # the pedestrian's box holds some of the car's points too
