"""Ego status by finite differences of poses, and the mmdet3d info reader's refusal of bad files."""

import pickle

import numpy as np
import pytest
from pyquaternion import Quaternion

from vad.conventions import EgoStatus
from vad.data.ego_motion import status_from_poses
from vad.data.transforms import pose_matrix


def _pose(x, y, yaw):
    return pose_matrix([x, y, 0.0], Quaternion(axis=[0, 0, 1], angle=yaw).elements)


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_backward_differences_recover_speed_acceleration_and_yaw_rate(heading):
    v0, acc, yaw_rate, dt = 6.0, 1.5, 0.2, 0.5
    r = np.array([[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]])

    def at(t):  # straight-line motion along the heading (yaw drifts independently, as a check of the frame)
        s = v0 * t + 0.5 * acc * t * t
        x, y = r @ [s, 0.0] + [50.0, -20.0]
        return _pose(x, y, heading + yaw_rate * t)

    st = status_from_poses(at(0.0), (at(-dt), -dt), (at(-2 * dt), -2 * dt))
    assert st[EgoStatus.VX] == pytest.approx(v0 - 0.5 * acc * dt)  # the mean speed over the last step
    assert st[EgoStatus.VY] == pytest.approx(0.0, abs=1e-9)
    assert st[EgoStatus.AX] == pytest.approx(acc)
    assert st[EgoStatus.YAW_RATE] == pytest.approx(yaw_rate)
    one = status_from_poses(at(0.0), (at(-dt), -dt), None)
    assert one[EgoStatus.VX] == pytest.approx(v0 - 0.5 * acc * dt) and one[EgoStatus.AX] == 0.0
    assert not status_from_poses(at(0.0), None, None).any()


def test_the_status_never_reads_a_later_pose():
    """A pose given as 'previous' with a positive time offset (a later frame) is refused: zeros."""
    assert not status_from_poses(_pose(0, 0, 0), (_pose(3.0, 0, 0), 0.5), None).any()


def test_yaw_rate_across_the_pi_wrap():
    st = status_from_poses(_pose(0, 0, -np.pi + 0.0), (_pose(0, 0, np.pi - 0.05), -0.5), None)
    assert st[EgoStatus.YAW_RATE] == pytest.approx(0.1)


def test_info_reader_refuses_missing_fields_and_foreign_globals(tmp_path):
    from vad.data.mmdet3d_info import InfoFormatError, load_info_keyframe
    from vad.data.scenarionet import ScenarioFormatError

    path = tmp_path / "info.pkl"
    path.write_bytes(pickle.dumps({"metainfo": {"categories": {"car": 0}}, "data_list": [{"token": "t"}]}))
    with pytest.raises(InfoFormatError, match="info.pkl: field 'images' missing"):
        load_info_keyframe(path)
    path.write_bytes(pickle.dumps({"x": Quaternion()}))
    with pytest.raises(ScenarioFormatError, match="refused to unpickle the global 'pyquaternion"):
        load_info_keyframe(path)


def test_can_bus_reader_is_causal_and_names_bad_fields(tmp_path):
    import json

    from vad.data.ego_motion import CanBusStatus, CanFormatError

    (tmp_path / "can_bus").mkdir()
    msgs = [{"utime": 1_000_000 + 20_000 * i, "vel": [float(i), 0.0, 0.0], "accel": [0.0, 0.0, 9.8],
             "rotation_rate": [0.0, 0.0, 0.0]} for i in range(10)]  # fmt: skip
    (tmp_path / "can_bus" / "any-name_pose.json").write_text(json.dumps(msgs))
    can = CanBusStatus(tmp_path)
    assert can.status("any-name", 1_000_000 + 20_000 * 4 + 19_000)[EgoStatus.VX] == 4.0  # not the later one
    assert can.status("any-name", 999_000) is None  # nothing before it
    assert can.status("other", 1_000_000) is None  # no file: not covered
    msgs[3]["vel"] = [1.0, float("nan"), 0.0]
    (tmp_path / "can_bus" / "bad_pose.json").write_text(json.dumps(msgs))
    with pytest.raises(CanFormatError, match=r"bad_pose.json: message 3: field 'vel'"):
        can.status("bad", 1_000_000)
