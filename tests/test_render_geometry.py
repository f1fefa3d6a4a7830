"""The synthetic camera renderer draws things where the devkit's `view_points` projection says they are."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nuscenes.utils.geometry_utils import view_points

from vad.synth.ground import ASPHALT, GRASS, SIDEWALK, rasterize_ground
from vad.synth.render import render_camera, render_layers
from vad.synth.render_preview import camera_to_ego

W, H = 320, 180
K_FRONT = np.array([[253.0, 0.0, 160.0], [0.0, 253.0, 90.0], [0.0, 0.0, 1.0]])  # nuScenes CAM_FRONT / 5
K_WIDE = np.array([[160.0, 0.0, 158.0], [0.0, 160.0, 92.0], [0.0, 0.0, 1.0]])  # CAM_BACK-like


def _road_world(sidewalk: float = 2.5):
    road = np.array([[-60.0, -7.0], [120.0, -7.0], [120.0, 7.0], [-60.0, 7.0]])
    xs = np.linspace(0.0, 60.0, 13)
    marks = [
        (np.stack([xs, np.full_like(xs, -1.75)], 1), "solid_white"),
        (np.stack([xs, np.full_like(xs, 1.75)], 1), "dashed_white"),
        (np.stack([xs, np.full_like(xs, 5.0)], 1), "solid_yellow"),
    ]
    crossing = np.array([[24.0, -6.5], [27.0, -6.5], [27.0, 6.5], [24.0, 6.5]])
    return rasterize_ground([road], [crossing], marks, (-70.0, -40.0, 130.0, 40.0), sidewalk_width=sidewalk)


GROUND = _road_world()


def _project(points: np.ndarray, K: np.ndarray, cam_to_world: np.ndarray) -> np.ndarray:
    """(N, 3) world -> (N, 2) continuous pixel coordinates, with the devkit's own projection."""
    world_to_cam = np.linalg.inv(cam_to_world)
    pc = world_to_cam[:3, :3] @ points.T + world_to_cam[:3, 3:4]
    return view_points(pc, K, normalize=True)[:2].T


def _corners(box: np.ndarray) -> np.ndarray:
    x, y, z, ln, w, h, yaw = box
    sx = np.array([1, 1, -1, -1, 1, 1, -1, -1]) * ln / 2
    sy = np.array([1, -1, -1, 1, 1, -1, -1, 1]) * w / 2
    sz = np.array([1, 1, 1, 1, -1, -1, -1, -1]) * h / 2
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([x + c * sx - s * sy, y + s * sx + c * sy, z + sz], 1)


CAMERAS = {  # name: (K, cam_to_world)
    "front": (K_FRONT, camera_to_ego(0.0, (1.7, 0.0, 1.55))),
    "yawed_pitched": (K_FRONT, camera_to_ego(np.deg2rad(30.0), (1.5, 0.5, 1.6), pitch=np.deg2rad(4.0))),
    "wide_back": (K_WIDE, camera_to_ego(np.pi, (0.0, 0.0, 1.55))),
}


@pytest.mark.parametrize("cam", sorted(CAMERAS))
def test_box_lands_where_its_corners_project(cam):
    K, T = CAMERAS[cam]
    axis = T[:3, 2]  # optical axis in the world
    centre = T[:3, 3] + 12.0 * axis
    box = np.array([centre[0], centre[1], 0.8, 4.5, 1.9, 1.6, 0.3])
    uv = _project(_corners(box), K, T)  # (8, 2) [px]
    layers = render_layers(GROUND, box[None], ["vehicle.car"], K, T, W, H, shadows=False)
    rows, cols = np.nonzero(layers.agent == 0)
    assert rows.size > 100
    # the drawn silhouette spans exactly the projected corners' rectangle (pixel centres inside it)
    assert abs(cols.min() - np.ceil(uv[:, 0].min() - 0.5)) <= 1
    assert abs(cols.max() - np.floor(uv[:, 0].max() - 0.5)) <= 1
    assert abs(rows.min() - np.ceil(uv[:, 1].min() - 0.5)) <= 1
    assert abs(rows.max() - np.floor(uv[:, 1].max() - 0.5)) <= 1
    # every corner, nudged 2 px towards the silhouette's middle, is covered by the agent
    mid = uv.mean(axis=0)
    for p in uv:
        q = p + 2.0 * (mid - p) / np.linalg.norm(mid - p)
        assert layers.agent[int(q[1]), int(q[0])] == 0, (cam, p)
    # the image changes only where the agent is drawn, and there almost everywhere (a dark tyre pixel may
    # happen to match the asphalt behind it)
    empty = render_camera(GROUND, np.zeros((0, 7)), [], K, T, W, H, shadows=False)
    changed = np.any(layers.image != empty, axis=-1)
    assert not np.any(changed & (layers.agent != 0))
    assert np.count_nonzero(changed) >= 0.98 * rows.size


def test_depth_is_the_distance_to_the_nearest_face():
    K, T = CAMERAS["front"]
    box = np.array([15.0, 0.0, 0.8, 4.0, 2.0, 1.6, 0.0])
    layers = render_layers(GROUND, box[None], ["vehicle.car"], K, T, W, H)
    uv = _project(np.array([[13.0, 0.0, 0.8]]), K, T)[0]
    assert layers.agent[int(uv[1]), int(uv[0])] == 0
    assert layers.depth[int(uv[1]), int(uv[0])] == pytest.approx(13.0 - 1.7, abs=1e-3)


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
def test_near_box_hides_far_box_in_any_order(order):
    K, T = CAMERAS["front"]
    near = np.array([10.0, 0.0, 0.8, 4.5, 1.9, 1.6, 0.0])
    far = np.array([22.0, 0.3, 1.6, 11.0, 2.8, 3.2, 0.0])  # a bus: taller, so it shows above the car
    boxes = np.stack([near, far])[list(order)]
    classes = ["vehicle.car", "vehicle.bus.rigid"]
    classes = [classes[i] for i in order]
    layers = render_layers(GROUND, boxes, classes, K, T, W, H)
    i_near, i_far = order.index(0), order.index(1)
    near_uv = _project(np.array([[near[0] - near[3] / 2, 0.0, 0.8]]), K, T)[0]
    assert layers.agent[int(near_uv[1]), int(near_uv[0])] == i_near
    above = _project(np.array([[far[0] - far[3] / 2, 0.3, 2.9]]), K, T)[0]
    assert layers.agent[int(above[1]), int(above[0])] == i_far
    # the far box keeps no pixel inside the near box's silhouette
    uv = _project(_corners(near), K, T)
    inner = layers.agent[
        int(uv[:, 1].min()) + 2 : int(uv[:, 1].max()) - 1, int(uv[:, 0].min()) + 2 : int(uv[:, 0].max()) - 1
    ]
    assert inner.size > 0 and np.all(inner == i_near)
    # the same picture whatever the box order
    ref = render_layers(GROUND, np.stack([near, far]), ["vehicle.car", "vehicle.bus.rigid"], K, T, W, H)
    assert np.array_equal(layers.image, ref.image)


def _nearest_class(rgb: np.ndarray) -> str:
    refs = {"road": ASPHALT, "sidewalk": SIDEWALK, "grass": GRASS}
    return min(refs, key=lambda k: np.linalg.norm(rgb.astype(float) - refs[k]))


@pytest.mark.parametrize("x", [15.0, 19.0, 22.0])
@pytest.mark.parametrize("edge_y, inward", [(7.0, -1.0), (-7.0, 1.0)])
def test_ground_colour_changes_at_the_drivable_edge(x, edge_y, inward):
    K, T = CAMERAS["front"]
    img = render_camera(GROUND, np.zeros((0, 7)), [], K, T, W, H)
    e = _project(np.array([[x, edge_y, 0.0]]), K, T)[0]
    inside = _project(np.array([[x, edge_y + inward * 0.5, 0.0]]), K, T)[0]
    step = np.sign(inside[0] - e[0])  # image direction towards the road
    assert 10 <= e[0] < W - 10 and 0 <= e[1] < H, e  # the test looks at an edge in view
    row = int(e[1])
    assert _nearest_class(img[row, int(e[0] + 2.5 * step)]) == "road"
    assert _nearest_class(img[row, int(e[0] - 2.5 * step)]) == "sidewalk"
    # and the change happens within a pixel and a half of the projected edge
    cols = np.arange(int(e[0] - 8 * step), int(e[0] + 8 * step), int(step))
    labels = [_nearest_class(img[row, c]) for c in cols]
    first_road = cols[labels.index("road")] + 0.5
    assert abs(first_road - e[0]) <= 1.5


def test_markings_appear_where_projected():
    K, T = CAMERAS["front"]
    img = render_camera(GROUND, np.zeros((0, 7)), [], K, T, W, H).astype(int)

    def near(x, y):
        """(9, 3) colours of the 3 x 3 pixels around the projection of ground point (x, y)."""
        uv = _project(np.array([[x, y, 0.0]]), K, T)[0]
        assert 1 <= uv[0] < W - 1 and 1 <= uv[1] < H - 1, (x, y, uv)  # the test looks at paint in view
        u, v = int(uv[0]), int(uv[1])
        return img[v - 1 : v + 2, u - 1 : u + 2].reshape(-1, 3)

    def white(x, y):
        return near(x, y).min(axis=1).max() > 150

    def bare(x, y):
        return near(x, y).max() < 120

    for x in (8.0, 12.0, 16.0):
        assert white(x, -1.75) and bare(x, -1.1) and bare(x, -2.4), x  # solid white, asphalt either side
    for x in (12.0, 16.0, 20.0):
        rgb = near(x, 5.0)
        yellow = (rgb[:, 0] > 150) & (rgb[:, 1] > 110) & (rgb[:, 2] < 100)
        assert yellow.any() and bare(x, 4.3), x
    # dashed: 3 m paint from x = 0, 5 m gaps (dashes on [0, 3), [8, 11), [16, 19))
    assert white(9.5, 1.75) and bare(13.5, 1.75) and white(17.5, 1.75) and bare(14.5, 1.75)


def test_zebra_crossing_has_stripes_across_the_road():
    K, T = CAMERAS["front"]
    img = render_camera(GROUND, np.zeros((0, 7)), [], K, T, W, H).astype(int)
    ys = np.arange(-5.5, 5.5, 0.05)
    uv = _project(np.stack([np.full_like(ys, 25.5), ys, np.zeros_like(ys)], 1), K, T)
    bright = img[uv[:, 1].astype(int), uv[:, 0].astype(int)].min(axis=1) > 150
    transitions = np.count_nonzero(bright[1:] != bright[:-1])
    assert transitions >= 16  # ~22 stripes of 0.5 m over 11 m
    assert 0.3 < bright.mean() < 0.7


def test_camera_inside_or_behind_and_empty_scenes():
    K, T = CAMERAS["front"]
    behind = np.array([[-10.0, 0.0, 0.8, 4.5, 1.9, 1.6, 0.0]])
    assert np.all(render_layers(GROUND, behind, ["vehicle.car"], K, T, W, H).agent == -1)
    around = np.array([[1.7, 0.0, 1.0, 6.0, 3.0, 3.0, 0.0]])  # the camera sits inside this box
    assert np.all(render_layers(GROUND, around, ["vehicle.car"], K, T, W, H).agent == -1)
    beside = np.array([[1.0, 2.5, 0.8, 4.5, 1.9, 1.6, 0.0]])  # straddles the camera plane, partly in view
    left = render_layers(
        GROUND,
        beside,
        ["vehicle.car"],
        CAMERAS["yawed_pitched"][0],
        camera_to_ego(np.deg2rad(55), (1.5, 0.5, 1.55)),
        W,
        H,
    )
    assert np.count_nonzero(left.agent == 0) > 200
    up = camera_to_ego(0.0, (0.0, 0.0, 1.5), pitch=-np.pi / 2 + 0.01)  # looking straight up: sky only
    sky = render_layers(GROUND, np.zeros((0, 7)), [], K, up, W, H)
    assert np.all(np.isinf(sky.depth)) and np.all(sky.image[..., 2] > sky.image[..., 0])


@pytest.mark.parametrize(
    "category, size",
    [
        ("human.pedestrian.adult", (0.7, 0.7, 1.75)),
        ("vehicle.bicycle", (1.8, 0.6, 1.3)),
        ("vehicle.motorcycle", (2.1, 0.8, 1.5)),
        ("movable_object.trafficcone", (0.45, 0.45, 0.9)),
        ("vehicle.truck", (7.5, 2.5, 3.0)),
    ],
)
def test_every_drawn_pixel_lies_inside_the_projected_gt_box(category, size):
    K, T = CAMERAS["yawed_pitched"]
    centre = T[:3, 3] + 9.0 * T[:3, 2]
    box = np.array([centre[0], centre[1], size[2] / 2, *size, 1.1])
    layers = render_layers(GROUND, box[None], [category], K, T, W, H)
    rows, cols = np.nonzero(layers.agent == 0)
    uv = _project(_corners(box), K, T)
    assert rows.size > 50
    assert cols.min() >= np.floor(uv[:, 0].min()) and cols.max() <= np.ceil(uv[:, 0].max())
    assert rows.min() >= np.floor(uv[:, 1].min()) and rows.max() <= np.ceil(uv[:, 1].max())
    # and the agent covers the projection of its box centre
    c = _project(box[None, :3], K, T)[0]
    assert np.any(layers.agent[int(c[1]) - 2 : int(c[1]) + 3, int(c[0]) - 2 : int(c[0]) + 3] == 0)


def _brute_force_hit(origin, direction, boxes):
    """Nearest (box index, depth) along one ray by a scalar slab test per box; -1 for ground or sky."""
    ground_t = -origin[2] / direction[2] if direction[2] < 0 else np.inf  # the ground hides what is below it
    best, best_t = -1, ground_t
    for i, (x, y, z, ln, w, h, yaw) in enumerate(boxes):
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box frame
        o, d = rot @ (origin - [x, y, z]), rot @ direction
        lo, hi = -np.inf, np.inf
        for a, half in enumerate((ln / 2, w / 2, h / 2)):
            if abs(d[a]) < 1e-12:
                if abs(o[a]) > half:
                    lo, hi = np.inf, -np.inf
                continue
            t1, t2 = sorted(((-half - o[a]) / d[a], (half - o[a]) / d[a]))
            lo, hi = max(lo, t1), min(hi, t2)
        if lo <= hi and lo > 0.05 and lo < best_t:
            best, best_t = i, lo
    return best, best_t


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_z_buffer_matches_a_per_pixel_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    boxes = np.stack(
        [
            rng.uniform(-25, 25, n),
            rng.uniform(-25, 25, n),
            rng.uniform(0.5, 1.5, n),
            rng.uniform(1.0, 9.0, n),
            rng.uniform(0.5, 3.0, n),
            rng.uniform(1.0, 3.0, n),
            rng.uniform(-np.pi, np.pi, n),
        ],
        axis=1,
    )
    T = camera_to_ego(
        rng.uniform(-np.pi, np.pi), (0.0, 0.0, rng.uniform(1.2, 2.0)), pitch=rng.uniform(-0.1, 0.2)
    )
    layers = render_layers(GROUND, boxes, ["vehicle.car"] * n, K_WIDE, T, W, H, shadows=False)
    drawn = np.argwhere(layers.agent >= 0)
    picks = [tuple(p) for p in rng.integers(0, [H, W], size=(30, 2))]
    picks += (
        [tuple(p) for p in drawn[rng.integers(0, len(drawn), size=min(30, len(drawn)))]] if len(drawn) else []
    )
    Kinv = np.linalg.inv(K_WIDE)
    for v, u in picks:
        d = T[:3, :3] @ (Kinv @ np.array([u + 0.5, v + 0.5, 1.0]))
        i, t = _brute_force_hit(T[:3, 3], d / (Kinv @ np.array([u + 0.5, v + 0.5, 1.0]))[2], boxes)
        assert layers.agent[v, u] == i, (seed, u, v)
        if i >= 0:
            assert layers.depth[v, u] == pytest.approx(t, rel=1e-4)
