"""The shapely operations the verifier confirms its decisive values with, called at shapely's compiled layer.

shapely 2.0's public functions (`shapely.distance`, `shapely.polygons`, ...) are thin Python wrappers around
the vectorised GEOS functions of `shapely.lib`: a decorator that marks object arrays read-only while GEOS
runs without the GIL, and argument handling. On the one or two geometries the verifier confirms at a time
that wrapper costs ~10 us a call, three to four times the GEOS work itself. These are the same `shapely.lib`
calls the public functions make for these arguments in shapely 2.0.x (as pinned in pyproject.toml), so
every number is GEOS's own, as before; the verifier calls them from one thread on arrays it does not share.
With any other shapely version (whose compiled layer may take other arguments) the public functions are
used instead.
"""

from __future__ import annotations

import numpy as np
import shapely

COMPILED = shapely.__version__.startswith("2.0.")  # the layer these calls were checked against
if COMPILED:
    from shapely import lib as _lib

    _distance = _lib.distance
    _shortest_line = _lib.shortest_line
    _get_point = _lib.get_point
    _line_locate_point = _lib.line_locate_point
    _line_interpolate_point = _lib.line_interpolate_point
    _length = _lib.length
    _get_coordinates = _lib.get_coordinates
    _linearrings = _lib.linearrings
    _linestrings = _lib.linestrings
    _polygons = _lib.polygons


def distance(a, b) -> np.ndarray:
    """GEOS distance between geometries (broadcast), as `shapely.distance`."""
    return _distance(a, b) if COMPILED else shapely.distance(a, b)


def nearest_point_on(lines, others):
    """The point of each of `lines` nearest to the geometry in `others` (broadcast): the first point of
    `shapely.shortest_line(lines, others)`."""
    if not COMPILED:
        return shapely.get_point(shapely.shortest_line(lines, others), 0)
    return _get_point(_shortest_line(lines, others), np.intc(0))


def line_locate_point(lines, points) -> np.ndarray:
    """[m] distance along each line to the projection of the point, as `shapely.line_locate_point`."""
    return _line_locate_point(lines, points) if COMPILED else shapely.line_locate_point(lines, points)


def line_interpolate_point(lines, distances):
    """The point at each distance [m] along each line, as `shapely.line_interpolate_point`."""
    return _line_interpolate_point(lines, distances) if COMPILED else shapely.line_interpolate_point(lines, distances)


def length(geometries) -> np.ndarray:
    """[m] GEOS length, as `shapely.length`."""
    return _length(geometries) if COMPILED else shapely.length(geometries)


def coordinates(geometries) -> np.ndarray:
    """(N, 2) x, y of every point of the geometries, as `shapely.get_coordinates`."""
    if not COMPILED:
        return shapely.get_coordinates(geometries)
    return _get_coordinates(np.asarray(geometries, dtype=np.object_), False, False)


def polygons(corners: np.ndarray):
    """Polygons without holes from their corners (..., K, 2) [m] (rings closed by GEOS), as
    `shapely.polygons(corners)`: one geometry for (K, 2), an object array otherwise."""
    if not COMPILED:
        return shapely.polygons(corners)
    rings = _linearrings(np.asarray(corners, np.float64))
    shape = rings.shape + (0,) if isinstance(rings, np.ndarray) else (0,)
    return _polygons(rings, np.empty(shape, dtype=object))


def linestrings(coords: np.ndarray):
    """Line strings from their points (..., N, 2) [m], as `shapely.linestrings(coords)`."""
    if not COMPILED:
        return shapely.linestrings(coords)
    return _linestrings(np.asarray(coords, np.float64))
