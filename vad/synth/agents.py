"""What populates a synthetic scene: the agent specifications the scenario planner hands to the simulator.

An `Agent` is a vehicle (lane following with IDM, optional lane change and hard braking), a pedestrian
(walking a polyline once a trigger fires) or a static object (barrier, cone, parked car). The ego is a vehicle
with `ego=True` whose reference point is the rear axle; every other agent's reference point is its box centre.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from vad.synth.path import Path

AGENT_KINDS = ("vehicle", "pedestrian", "static")

# nuScenes category -> (length, width, height) [m] typical of the dataset, and the kind of motion
CATEGORY_SIZES: dict[str, tuple[float, float, float]] = {
    "vehicle.car": (4.6, 1.95, 1.7),
    "vehicle.truck": (6.9, 2.5, 2.9),
    "vehicle.bus.rigid": (11.0, 2.9, 3.5),
    "vehicle.construction": (6.5, 2.8, 3.2),
    "vehicle.trailer": (12.0, 2.9, 3.9),
    "vehicle.motorcycle": (2.1, 0.8, 1.5),
    "vehicle.bicycle": (1.75, 0.6, 1.3),
    "human.pedestrian.adult": (0.73, 0.67, 1.75),
    "movable_object.barrier": (0.5, 2.5, 1.0),
    "movable_object.trafficcone": (0.41, 0.41, 1.07),
}


@dataclass
class LaneChange:
    d_to: float  # [m] target lateral offset from the path
    duration: float = 3.0  # [s]
    earliest: float = 0.0  # [s] not before this time
    when_blocked: bool = False  # only once the leader is a stopped obstacle (the ego's overtaking)
    forced: bool = False  # start at `earliest` whatever the target lane holds (a cut-in)
    started: float | None = None  # [s] set by the simulator
    d_from: float = 0.0  # [m] set by the simulator at the start
    s_start: float = 0.0  # [m] arc length where it starts (set by the simulator)
    length: float = 1.0  # [m] distance it takes: speed at the start x duration, at least 10 m (simulator)


@dataclass
class Brake:
    at: float  # [s] start time
    decel: float  # [m/s^2] > 0
    duration: float  # [s]


@dataclass
class Agent:
    category: str
    size: tuple[float, float, float]  # (length, width, height) [m]
    kind: str  # one of AGENT_KINDS
    path: Path | None = None  # vehicles and pedestrians
    s0: float = 0.0  # [m] initial arc length on the path
    d0: float = 0.0  # [m] initial lateral offset (left positive)
    v0: float = 0.0  # [m/s] initial speed
    v_desired: float = 0.0  # [m/s]
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # static objects: x, y [m], yaw [rad]
    ego: bool = False
    lane_change: LaneChange | None = None
    brake: Brake | None = None
    start_time: float = 0.0  # [s] pedestrians walk from this time on
    trigger_s: float | None = None  # pedestrians: also wait until the ego's front passes this s on its path
    trigger_dist: float = 0.0  # [m] ... minus this distance (plus the ego's braking distance)
    wait_for_gap: bool = False  # pedestrians: wait at the kerb until no vehicle is about to pass
    headway: float = 1.5  # [s] IDM time headway
    a_max: float = 1.5  # [m/s^2] IDM acceleration
    b_comf: float = 2.5  # [m/s^2] IDM comfortable deceleration
    b_max: float = 8.0  # [m/s^2] hardest braking
    tags: list[str] = field(default_factory=list)  # hazards this agent plays a part in

    @property
    def front(self) -> float:
        """[m] from the reference point to the front bumper along the heading."""
        return self.size[0] / 2 + (1.3 if self.ego else 0.0)

    @property
    def back(self) -> float:
        return self.size[0] / 2 - (1.3 if self.ego else 0.0)
