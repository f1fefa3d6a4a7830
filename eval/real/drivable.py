"""The real nuScenes drivable area (GeoJSON MultiPolygons in map coordinates), cut out around one keyframe.

`../shared/data/nuscenes-maps/drivable-area/<name>_drivable_area.json` holds one GeoJSON MultiPolygon per
map in global (map) metres. `DrivableAreas(folder).local(location, ego_to_global)` returns the area within
`radius` of the ego, transformed into that keyframe's t0 ego frame (x forward, y left, rear-axle origin), as
a shapely geometry. The files cover most but not all of the roads the mini scenes drive (scene-0103 in
boston-seaport lies outside the Boston file): `local_if_mapped` answers None where the ego's own box centre
at t0 is not on the area, and those keyframes have no off-road numbers. `offroad_steps` says, per plan waypoint, whether the ego footprint leaves it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from eval.metrics.plan_geometry import box_corners, ego_boxes
from vad.conventions import EGO_REAR_AXLE_TO_CENTER

# nuScenes location -> file name stem of its drivable-area GeoJSON
LOCATION_FILES = {
    "boston-seaport": "boston",
    "singapore-hollandvillage": "holland_village",
    "singapore-onenorth": "onenorth",
    "singapore-queenstown": "queenstown",
}
OFFROAD_TOLERANCE = 0.05  # [m^2] footprint area outside the drivable area that still counts as on-road


class DrivableAreaError(ValueError):
    """A drivable-area file is missing or malformed (names the file and the field)."""


def load_geojson_area(path: str | os.PathLike):
    """One GeoJSON (Multi)Polygon file -> a valid shapely geometry in map coordinates [m]."""
    import shapely
    from shapely.geometry import shape

    path = Path(path)
    if not path.is_file():
        raise DrivableAreaError(f"{path}: drivable-area file not found")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DrivableAreaError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, dict):
        raise DrivableAreaError(f"{path}: expected a GeoJSON object")
    kind = data.get("type")
    if kind not in ("Polygon", "MultiPolygon"):
        raise DrivableAreaError(f"{path}: field 'type' is {kind!r}; valid choices: 'Polygon', 'MultiPolygon'")
    if not isinstance(data.get("coordinates"), list):
        raise DrivableAreaError(f"{path}: field 'coordinates' must be a list")
    try:
        geom = shape(data)
    except (ValueError, TypeError, IndexError) as e:
        raise DrivableAreaError(f"{path}: field 'coordinates' is not a valid {kind} ({e})") from e
    if geom.is_empty:
        raise DrivableAreaError(f"{path}: field 'coordinates' holds an empty {kind}")
    parts = [g for g in shapely.get_parts(shapely.make_valid(geom)) if g.geom_type in ("Polygon", "MultiPolygon")]
    geom = shapely.union_all(parts)  # repaired polygons only (make_valid may add stray lines)
    shapely.prepare(geom)
    return geom


class DrivableAreas:
    """The four maps' drivable areas, loaded on first use."""

    def __init__(self, folder: str | os.PathLike, radius: float = 70.0):
        self.folder = Path(folder)
        self.radius = float(radius)  # [m] half-size of the square cut out around the ego
        self._maps: dict[str, object] = {}

    def area(self, location: str):
        if location not in LOCATION_FILES:
            raise DrivableAreaError(f"unknown nuScenes location {location!r}; valid: {sorted(LOCATION_FILES)}")
        if location not in self._maps:
            self._maps[location] = load_geojson_area(self.folder / f"{LOCATION_FILES[location]}_drivable_area.json")
        return self._maps[location]

    def local(self, location: str, ego_to_global: np.ndarray):
        """The drivable area near the ego in the t0 ego frame [m] (a shapely geometry)."""
        import shapely
        from shapely import affinity, box

        m = np.asarray(ego_to_global, dtype=np.float64)
        x0, y0 = float(m[0, 3]), float(m[1, 3])
        r = self.radius
        near = shapely.intersection(self.area(location), box(x0 - r, y0 - r, x0 + r, y0 + r))
        inv = np.linalg.inv(m)  # global -> ego; the 2D part (map and ego z axes are both up)
        a, b, c, d = inv[0, 0], inv[0, 1], inv[1, 0], inv[1, 1]
        local = affinity.affine_transform(near, [a, b, c, d, inv[0, 3], inv[1, 3]])
        shapely.prepare(local)
        return local

    def local_if_mapped(self, location: str, ego_to_global: np.ndarray):
        """`local`, or None where the file does not map the ego's own position at t0 (partial maps)."""
        area = self.local(location, ego_to_global)
        import shapely

        return area if bool(shapely.contains_xy(area, EGO_REAR_AXLE_TO_CENTER, 0.0)) else None


def offroad_steps(plan: np.ndarray, area, tolerance: float = OFFROAD_TOLERANCE) -> np.ndarray:
    """(T,) bool: the heading-aware ego footprint at waypoint t has more than `tolerance` m^2 off `area`."""
    import shapely

    plan = np.asarray(plan, dtype=np.float64)
    foot = shapely.polygons(box_corners(ego_boxes(plan, rotate=True)))  # (T,)
    outside = shapely.area(shapely.difference(foot, area))
    return np.asarray(outside > tolerance, dtype=bool)
