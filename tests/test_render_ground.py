"""The ground raster: pixel convention, exact polygon fills, paint, determinism and its error messages."""

from __future__ import annotations

import numpy as np
import pytest

from vad.synth.ground import ASPHALT, GRASS, SIDEWALK, GroundRaster, Surface, fill_polygon, rasterize_ground

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _is_road(img: np.ndarray) -> np.ndarray:
    img = img.astype(float)
    d = [np.linalg.norm(img - np.asarray(c, float), axis=-1) for c in (ASPHALT, SIDEWALK, GRASS)]
    return (d[0] < d[1]) & (d[0] < d[2])


def test_pixel_convention_and_bounds():
    g = rasterize_ground([SQUARE], [], [], (-1.0, -1.0, 2.0, 2.0), 0.1, sidewalk_width=0.0)
    assert g.image.shape == (30, 30, 3) and g.image.dtype == np.uint8
    assert g.origin == (-1.0, 2.0) and g.bounds == (-1.0, -1.0, 2.0, 2.0)
    assert np.array_equal(_is_road(g.image), g.surface == Surface.ROAD)
    rows, cols = np.nonzero(g.surface == Surface.ROAD)
    # exactly the 10 x 10 pixels whose centres lie in the 1 m square; row 0 is the northern edge (y = 2)
    assert rows.size == 100
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (10, 19, 10, 19)
    assert np.allclose(g.world_to_pixel(np.array([0.0, 1.0])), [10.0, 10.0])
    assert _is_road(g.colour_at(np.array([[0.5, 0.5]])))[0]
    assert not _is_road(g.colour_at(np.array([[1.05, 0.5], [-0.05, 0.5]]))).any()
    assert tuple(g.colour_at(np.array([50.0, 50.0]))) == g.outside_colour


def test_fill_polygon_matches_point_in_polygon_with_holes():
    from shapely import contains_xy
    from shapely.geometry import Point, Polygon

    outer = np.array([[0.3, 0.2], [7.7, 1.1], [6.2, 6.9], [1.1, 5.3]])
    hole = np.array([[2.5, 2.5], [4.4, 2.6], [3.9, 4.1]])
    mask = np.zeros((80, 90), dtype=bool)
    fill_polygon(mask, [outer, hole], (0.0, 8.0), 0.1)
    r, c = np.mgrid[0:80, 0:90]
    x, y = (c + 0.5) * 0.1, 8.0 - (r + 0.5) * 0.1
    poly = Polygon(outer, [hole])
    exact = contains_xy(poly, x, y)
    on_edge = np.vectorize(lambda a, b: poly.boundary.distance(Point(a, b)) < 1e-9)(x, y)
    assert np.count_nonzero(mask) > 1000 and np.count_nonzero(on_edge) < 10
    assert np.array_equal(mask[~on_edge], exact[~on_edge])


def test_sidewalk_and_crossing_and_paint_layers():
    road = np.array([[-20.0, -5.0], [20.0, -5.0], [20.0, 5.0], [-20.0, 5.0]])
    crossing = np.array([[-2.0, -5.0], [2.0, -5.0], [2.0, 5.0], [-2.0, 5.0]])
    line = (np.array([[-20.0, 0.0], [20.0, 0.0]]), "solid_yellow")
    g = rasterize_ground([road], [crossing], [line], (-25.0, -12.0, 25.0, 12.0), 0.1, sidewalk_width=2.0)

    def at(x, y):
        return g.colour_at(np.array([x, y])).astype(float)

    assert _is_road(at(10.0, 3.0)[None])[0]
    side = at(10.0, 6.0)
    assert np.linalg.norm(side - SIDEWALK) < np.linalg.norm(side - GRASS)
    grass = at(10.0, 9.0)
    assert np.linalg.norm(grass - GRASS) < np.linalg.norm(grass - SIDEWALK)
    r, gr, b = at(10.0, 0.0)
    assert r > 150 and gr > 110 and b < 100  # yellow paint
    # zebra: stripes repeat across the road (along y) and run along it (constant along x)
    ys = np.arange(-4.5, 4.5, 0.05)
    stripes = g.colour_at(np.stack([np.full_like(ys, 1.0), ys], 1)).min(axis=1) > 150
    assert np.count_nonzero(stripes[1:] != stripes[:-1]) >= 14
    xs = np.arange(-1.8, 1.8, 0.05)
    y_stripe = ys[np.flatnonzero(stripes)[len(np.flatnonzero(stripes)) // 2]]
    assert np.all(g.colour_at(np.stack([xs, np.full_like(xs, y_stripe)], 1)).min(axis=1) > 150)


def test_deterministic_for_a_seed_and_textured():
    args = (
        [SQUARE * 10],
        [],
        [(np.array([[0.0, 5.0], [10.0, 5.0]]), "dashed_white")],
        (-5.0, -5.0, 15.0, 15.0),
    )
    a = rasterize_ground(*args, seed=3)
    b = rasterize_ground(*args, seed=3)
    c = rasterize_ground(*args, seed=4)
    assert np.array_equal(a.image, b.image)
    assert not np.array_equal(a.image, c.image)
    assert np.array_equal(a.surface, c.surface)  # the noise never changes what is where
    assert np.array_equal(_is_road(a.image), a.surface == Surface.ROAD)  # and road still looks like road
    road = a.image[a.surface == Surface.ROAD].astype(float)
    assert road.std(axis=0).min() > 2.0  # texture, not a flat fill


def test_pyramid_levels_average():
    g = rasterize_ground([SQUARE], [], [], (-1.0, -1.0, 2.0, 2.0), 0.1)
    pyr = g.pyramid
    assert pyr[0] is g.image and pyr[1].shape == (15, 15, 3) and pyr[2].shape == (7, 7, 3)
    block = g.image[:2, :2].astype(float).mean(axis=(0, 1))
    assert np.allclose(pyr[1][0, 0], block, atol=0.51)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(markings=[(np.zeros((2, 2)), "dotted_red")]), "solid_white, dashed_white, solid_yellow"),
        (dict(drivable=[np.zeros((2, 2))]), r"drivable\[0\]"),
        (dict(crossings=[np.full((4, 2), np.nan)]), r"crossings\[0\] contains non-finite"),
        (dict(bounds=(0.0, 0.0, -1.0, 1.0)), "bounds"),
        (dict(resolution=0.0), "resolution"),
    ],
)
def test_bad_input_errors(kwargs, match):
    args = dict(drivable=[SQUARE], crossings=[], markings=[], bounds=(-1.0, -1.0, 2.0, 2.0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        rasterize_ground(**args)


def test_ground_raster_validates_its_fields():
    with pytest.raises(ValueError, match="uint8"):
        GroundRaster(image=np.zeros((4, 4, 3), np.float32), origin=(0.0, 0.0), resolution=0.1)
    with pytest.raises(ValueError, match="resolution"):
        GroundRaster(image=np.zeros((4, 4, 3), np.uint8), origin=(0.0, 0.0), resolution=-1.0)
