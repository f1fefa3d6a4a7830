"""The ego's route in a highway-env road network as one path: arc length <-> position over chained lanes.

highway: the ego's current lane, then the lane that continues it; intersection: the shortest path from the
ego's lane to the env's destination. Lanes are highway-env `AbstractLane`s (position(s, lat),
local_coordinates(xy)).
"""

from __future__ import annotations

import numpy as np


class RouteLanes:
    def __init__(self, network, lane_indices: list[tuple]):
        if not lane_indices:
            raise ValueError("a route needs at least one lane")
        self.indices = list(lane_indices)
        self.lanes = [network.get_lane(i) for i in self.indices]
        self.starts = np.concatenate([[0.0], np.cumsum([lane.length for lane in self.lanes])])  # (K + 1,) [m]

    @staticmethod
    def for_vehicle(env, vehicle) -> RouteLanes:
        u = env.unwrapped
        net = u.road.network
        start = vehicle.lane_index
        dest = u.config.get("destination")
        if dest:
            nodes = net.shortest_path(start[1], dest)
            lanes = [start] + [(a, b, start[2] if start[2] < len(net.graph[a][b]) else 0)
                               for a, b in zip(nodes[:-1], nodes[1:], strict=True)]
        else:
            lanes = [start]
            nxt = net.next_lane(start, position=vehicle.position)
            if nxt is not None and nxt != start:
                lanes.append(nxt)
        return RouteLanes(net, lanes)

    @property
    def length(self) -> float:
        return float(self.starts[-1])

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """(arc length [m], lateral offset [m]) of a point on the nearest lane of the route."""
        best = None
        for k, lane in enumerate(self.lanes):
            s, lat = lane.local_coordinates(np.asarray(xy, dtype=np.float64))
            s_c = min(max(s, 0.0), lane.length)
            off = abs(lat) + abs(s - s_c)
            if best is None or off < best[0]:
                best = (off, float(self.starts[k] + s_c), float(lat))
        return best[1], best[2]

    def point(self, s: float) -> np.ndarray:
        """(2,) [m] position at arc length s (beyond the end: on the last lane's extension)."""
        k = int(np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.lanes) - 1))
        return np.asarray(self.lanes[k].position(s - self.starts[k], 0.0), dtype=np.float64)
