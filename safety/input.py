"""`FilterInput`: one plan in its predicted vectorized scene, numpy arrays in the t0 ego frame.

Frame: origin at the rear axle at t0, x forward, y left, yaw counter-clockwise from +x [rad]. SI units.
Construction never validates (bad numbers must reach `SafetyFilter.filter`, which answers `invalid_input`);
`safety.validate.validate_input` says what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

EGO_LENGTH = 4.084  # [m] nuScenes ego vehicle (as the ST-P3 / VAD metric uses)
EGO_WIDTH = 1.85  # [m]
EGO_REAR_AXLE_TO_CENTER = 1.3  # [m] box centre ahead of the rear axle along the heading

DIVIDER, PED_CROSSING, BOUNDARY = 0, 1, 2  # map classes (the project's MapClass order)
MAP_LABELS = ("divider", "ped_crossing", "boundary")


@dataclass(frozen=True)
class EgoState:
    speed: float = 0.0  # [m/s] at t0, along the heading
    accel: float = 0.0  # [m/s^2] at t0, longitudinal
    yaw_rate: float = 0.0  # [rad/s]
    length: float = EGO_LENGTH  # [m]
    width: float = EGO_WIDTH  # [m]
    rear_axle_to_center: float = EGO_REAR_AXLE_TO_CENTER  # [m]


def _empty(*shape: int) -> np.ndarray:
    return np.zeros(shape, dtype=np.float64)


@dataclass(frozen=True)
class FilterInput:
    plan: np.ndarray  # (T, 2) [m] raw rear-axle waypoints at t = 1..T
    ego: EgoState = field(default_factory=EgoState)
    dt: float = 0.5  # [s] between waypoints
    token: str = ""
    agent_boxes: np.ndarray = field(default_factory=lambda: _empty(0, 5))  # (N, 5) x, y [m], l, w [m], yaw [rad]
    agent_scores: np.ndarray = field(default_factory=lambda: _empty(0))  # (N,) confidence in [0, 1]
    agent_labels: tuple[str, ...] = ()  # (N,) class names
    mode_trajs: np.ndarray = field(default_factory=lambda: _empty(0, 0, 0, 2))  # (N, K, T, 2) [m] box centres, t=1..T
    mode_probs: np.ndarray = field(default_factory=lambda: _empty(0, 0))  # (N, K) probabilities
    mode_mask: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))  # (N, K) True = real mode
    map_points: tuple[np.ndarray, ...] = ()  # M polylines, each (P_i, 2) [m]
    map_labels: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (M,) 0 divider, 1 ped, 2 boundary
    map_scores: np.ndarray = field(default_factory=lambda: _empty(0))  # (M,) confidence

    @property
    def horizon(self) -> int:
        return int(np.shape(self.plan)[0]) if np.ndim(self.plan) >= 1 else 0

    @property
    def num_agents(self) -> int:
        return int(np.shape(self.agent_boxes)[0]) if np.ndim(self.agent_boxes) >= 1 else 0
