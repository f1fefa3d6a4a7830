"""Frames, units, time, ranges and named indices shared by every part of `vad` and `eval`.

Written down once, here and in docs/conventions.md. Frame: the ego frame at the current keyframe t0,
origin at the rear-axle centre, x forward, y left, z up, yaw counter-clockwise from +x in (-pi, pi].
SI units everywhere. `safety` keeps its own copy of the few numbers it needs (it never imports `vad`).
"""

from __future__ import annotations

from enum import IntEnum

# --- time -------------------------------------------------------------------------------------------
DT = 0.5  # [s] keyframe interval (2 Hz)
T_HISTORY = 4  # steps of ego/agent history (2 s)
T_FUTURE = 6  # steps of future (3 s)
METRIC_HORIZONS_S = (1.0, 2.0, 3.0)  # [s]

# --- ranges (the paper's perception range) ------------------------------------------------------------
X_RANGE = (-30.0, 30.0)  # [m] longitudinal
Y_RANGE = (-15.0, 15.0)  # [m] lateral
MAP_POINTS = 20  # points per map polyline

# --- ego footprint (nuScenes ego vehicle, as the ST-P3 / VAD metric uses) -------------------------------
EGO_LENGTH = 4.084  # [m]
EGO_WIDTH = 1.85  # [m]
EGO_REAR_AXLE_TO_CENTER = 1.3  # [m] box centre ahead of the rear axle along the heading

# --- command: derived from the GT ego future (lateral offset at 3 s beyond +-2 m), VAD's order ---------
COMMAND_LATERAL_THRESHOLD = 2.0  # [m]


class Command(IntEnum):
    TURN_RIGHT = 0
    TURN_LEFT = 1
    STRAIGHT = 2


class MapClass(IntEnum):
    DIVIDER = 0
    PED_CROSSING = 1
    BOUNDARY = 2


MAP_CLASS_NAMES = ("divider", "ped_crossing", "boundary")

# the ten nuScenes detection classes, in the devkit's order (nuscenes.eval.detection.constants)
DETECTION_CLASSES = (
    "car",
    "truck",
    "construction_vehicle",
    "bus",
    "trailer",
    "barrier",
    "motorcycle",
    "bicycle",
    "pedestrian",
    "traffic_cone",
)


class Box(IntEnum):
    """Last dimension of a box array (..., 9): centre [m], size [m], yaw [rad], velocity [m/s]."""

    X = 0
    Y = 1
    Z = 2
    L = 3  # length, along the heading
    W = 4  # width
    H = 5  # height
    YAW = 6
    VX = 7
    VY = 8


BOX_DIM = len(Box)


class EgoStatus(IntEnum):
    """Last dimension of the ego-status vector (5,), in the t0 ego frame."""

    VX = 0  # [m/s]
    VY = 1  # [m/s]
    AX = 2  # [m/s^2]
    AY = 3  # [m/s^2]
    YAW_RATE = 4  # [rad/s]


EGO_STATUS_DIM = len(EgoStatus)


def command_from_future(lateral_offset_3s: float) -> Command:
    """VAD's rule: y of the GT ego position at 3 s beyond +-2 m means a turn (y left is positive)."""
    if lateral_offset_3s >= COMMAND_LATERAL_THRESHOLD:
        return Command.TURN_LEFT
    if lateral_offset_3s <= -COMMAND_LATERAL_THRESHOLD:
        return Command.TURN_RIGHT
    return Command.STRAIGHT
