"""Pinhole camera renderer of the synthetic world: ground raster + agent boxes -> one RGB camera image.

Per pixel, a ray through the pixel centre (u + 0.5, v + 0.5) is cast from the camera centre:
- sky: a vertical gradient by the ray's elevation, with a hazy skyline of blocks and trees at infinity just
  above the horizon (what no other surface covers);
- ground: intersection with the plane z = 0, colour looked up in the `GroundRaster` (nearest texel of a
  mip level picked from the pixel's ground footprint, so distant paint fades instead of flickering),
  a soft contact shadow under each agent, distance haze;
- agents: a vectorised ray / oriented-box slab test over the box's projected rectangle only (clipped at
  the near plane), giving depth, entry face and hit point; the class style (`vad.synth.render_styles`)
  paints the face, the face normal shades it against a sun, a fill light and a weak light at the camera.
  Boxes go front to back, and pixels already nearer than a box's nearest corner skip its test.
Every surface writes only where it is nearer than what the z-buffer holds (true occlusion, any box order).

Frames: world z up; `cam_to_world` (4, 4) maps nuScenes camera coordinates (x right, y down, z forward) to
world; `K` (3, 3) maps camera coordinates to pixels as the devkit's `view_points` does. Depth is the camera
z-depth [m]. Pure numpy; no randomness (deterministic for the same inputs).
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vad.synth.ground import GroundRaster
from vad.synth.render_styles import (
    FACE_BACK,
    FACE_BOTTOM,
    FACE_FRONT,
    FACE_LEFT,
    FACE_RIGHT,
    FACE_TOP,
    parts,
    style_for,
    surface,
)


@dataclass(frozen=True)
class Lighting:
    """Light and atmosphere of the rendered world (RGB 0-255, directions in the world frame, z up)."""

    sun: tuple[float, float, float] = (0.45, 0.6, 0.85)  # direction towards the sun (normalised on use)
    ambient: float = 0.4  # brightness of a face that no light reaches
    view_strength: float = 0.22  # extra brightness of a face seen head-on (a light at the camera)
    sun_strength: float = 0.5
    fill_strength: float = 0.18  # light from the opposite side, so the two shadowed sides still differ
    fog_distance: float = 260.0  # [m] e-folding distance of the haze
    haze: tuple[int, int, int] = (196, 204, 212)
    sky_horizon: tuple[int, int, int] = (206, 216, 228)
    sky_zenith: tuple[int, int, int] = (96, 140, 206)
    ground_brightness: float = 1.0  # factor on the ground raster's colours
    skyline: bool = True  # distant buildings and trees along the horizon (at infinity: they turn, never near)
    skyline_seed: int = 0
    shadow_darkness: float = 0.45  # fraction of light removed under an agent
    shadow_margin: float = 0.4  # [m] soft edge of the contact shadow around the footprint


DEFAULT_LIGHTING = Lighting()


def random_lighting(seed: int) -> Lighting:
    """A plausible daytime variation of `DEFAULT_LIGHTING` (sun direction, strengths, haze, skyline), by seed.

    Meant per scene, so that one scene keeps one light while a dataset sees many.
    """
    rng = np.random.default_rng(seed)
    az, el = rng.uniform(-np.pi, np.pi), rng.uniform(np.deg2rad(25.0), np.deg2rad(70.0))
    sun = (float(np.cos(az) * np.cos(el)), float(np.sin(az) * np.cos(el)), float(np.sin(el)))
    haze = tuple(int(c) for c in np.clip(np.array(DEFAULT_LIGHTING.haze) + rng.uniform(-14, 10), 0, 255))
    return Lighting(
        sun=sun,
        ambient=float(rng.uniform(0.34, 0.48)),
        sun_strength=float(rng.uniform(0.35, 0.6)),
        fog_distance=float(rng.uniform(180.0, 400.0)),
        ground_brightness=float(rng.uniform(0.85, 1.12)),
        haze=haze,
        sky_horizon=tuple(
            int(c) for c in np.clip(np.array(DEFAULT_LIGHTING.sky_horizon) + rng.uniform(-12, 8), 0, 255)
        ),
        sky_zenith=tuple(
            int(c) for c in np.clip(np.array(DEFAULT_LIGHTING.sky_zenith) + rng.uniform(-20, 20, 3), 0, 255)
        ),
        skyline_seed=int(rng.integers(0, 2**31 - 1)),
    )


@dataclass(frozen=True, eq=False)
class CameraRender:
    """What one camera sees, with the z-buffer kept for checks (which agent is where, visibility)."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    depth: np.ndarray  # (H, W) float32 [m] camera z-depth of the visible surface, inf for sky
    agent: np.ndarray  # (H, W) int32 index into `boxes` of the visible agent, -1 for ground / sky


@lru_cache(maxsize=32)
def _camera_rays(k_bytes: bytes, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """-> (rays (H, W, 3) camera frame with z = 1, norms (H, W)); cached per intrinsics and image size."""
    K = np.frombuffer(k_bytes, dtype=np.float64).reshape(3, 3)
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)  # (H, W) [px] pixel centres
    pix = np.stack([u, v, np.ones_like(u)], axis=-1)  # (H, W, 3)
    rays = pix @ np.linalg.inv(K).T
    rays = rays / rays[..., 2:3]  # z = 1: the ray parameter t is the camera z-depth
    rays.setflags(write=False)
    norms = np.linalg.norm(rays, axis=-1)
    norms.setflags(write=False)
    return rays, norms


def _validate(boxes, classes, K, cam_to_world, width, height, instance_ids):
    boxes = np.asarray(boxes, dtype=np.float64)
    if boxes.size == 0:
        boxes = boxes.reshape(0, 7)
    if boxes.ndim != 2 or boxes.shape[1] < 7:
        raise ValueError(f"boxes must be (N, 7) x, y, z_centre, l, w, h, yaw, got shape {boxes.shape}")
    if not np.all(np.isfinite(boxes[:, :7])):
        raise ValueError("boxes contain non-finite values")
    if np.any(boxes[:, 3:6] <= 0):
        raise ValueError(
            f"boxes must have positive l, w, h; rows {np.flatnonzero(np.any(boxes[:, 3:6] <= 0, 1)).tolist()}"
        )
    if len(classes) != len(boxes):
        raise ValueError(f"classes has {len(classes)} names for {len(boxes)} boxes")
    if instance_ids is not None and len(instance_ids) != len(boxes):
        raise ValueError(f"instance_ids has {len(instance_ids)} entries for {len(boxes)} boxes")
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or abs(np.linalg.det(K)) < 1e-12:
        raise ValueError(f"K must be a finite invertible (3, 3) intrinsic matrix, got {K.tolist()}")
    T = np.asarray(cam_to_world, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"cam_to_world must be a finite (4, 4) matrix, got shape {T.shape}")
    R = T[:3, :3]
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-4 or np.linalg.det(R) < 0:
        raise ValueError("cam_to_world[:3, :3] must be a rotation matrix (orthonormal, det +1)")
    if int(width) != width or int(height) != height or width < 1 or height < 1:
        raise ValueError(f"width and height must be positive integers, got {width} x {height}")
    return boxes[:, :7], np.ascontiguousarray(K), T


def _tint(instance_id) -> float:
    """Stable per-instance brightness factor in [0.8, 1.15] (same agent, same shade in every frame)."""
    h = zlib.crc32(str(instance_id).encode("utf-8")) % 1000
    return 0.8 + 0.35 * h / 999.0


def _sky(elev: np.ndarray, light: Lighting) -> np.ndarray:
    """(H, W, 3) float32 sky colour from the sine of each ray's elevation (H, W)."""
    t = np.clip(elev / 0.4, 0.0, 1.0) ** 0.7
    hor = np.asarray(light.sky_horizon, np.float32)
    zen = np.asarray(light.sky_zenith, np.float32)
    sky = hor + (zen - hor) * t[..., None].astype(np.float32)
    sky[elev < 0] = light.haze
    return sky


def _fog(col: np.ndarray, dist: np.ndarray, light: Lighting) -> np.ndarray:
    f = (1.0 - np.exp(-dist / light.fog_distance)).astype(np.float32)[:, None]  # (n, 1)
    return col * (1.0 - f) + np.asarray(light.haze, np.float32) * f


@dataclass(frozen=True, eq=False)
class _ViewGeometry:
    """What depends only on the intrinsics, the image size, the camera's tilt and height over the ground.

    A camera on a planar ego keeps these from frame to frame, so they are computed once and cached.
    """

    sky: np.ndarray  # (H, W, 3) float32 sky colour
    depth: np.ndarray  # (H, W) float32 [m] camera depth of the ground, inf where the ray misses it
    t_map: np.ndarray  # (H, W) float64 [m] same as depth with nan where it misses (for shadows)
    rows: np.ndarray  # (n,) int pixel rows of ground hits
    cols: np.ndarray  # (n,) int pixel columns of ground hits
    rays: np.ndarray  # (n, 3) camera-frame rays (z = 1) of the ground hits
    t: np.ndarray  # (n,) [m] their depth
    fog: np.ndarray  # (n, 1) float32 haze fraction
    levels: tuple[tuple[int, np.ndarray], ...]  # (mip level, indices into the n hits) pairs
    low_rows: np.ndarray  # (m,) int pixel rows of sky just above the horizon (where the skyline may be)
    low_cols: np.ndarray  # (m,) int
    low_rays: np.ndarray  # (m, 3) their camera-frame rays
    low_elev: np.ndarray  # (m,) sine of their elevation


@lru_cache(maxsize=24)
def _view_geometry(k_bytes, width, height, tilt_bytes, height_m, mip_base, n_levels, light) -> _ViewGeometry:
    rays, norms = _camera_rays(k_bytes, width, height)
    K = np.frombuffer(k_bytes, dtype=np.float64).reshape(3, 3)
    tilt = np.frombuffer(tilt_bytes, dtype=np.float64)  # (3,) world z axis seen in camera coordinates
    dz = rays @ tilt  # (H, W) world z of each ray
    sky = _sky(dz / norms, light)
    hit = (dz < -1e-9) if height_m > 0 else np.zeros_like(dz, dtype=bool)
    rows, cols = np.nonzero(hit)
    t = -height_m / dz[rows, cols]  # (n,) [m]
    t_map = np.full((height, width), np.nan)
    t_map[rows, cols] = t
    depth = np.where(hit, t_map, np.inf).astype(np.float32)
    # mip level from the pixel's lateral ground footprint t / f (the minor axis of its ellipse): lane
    # geometry stays sharp across the image, paint far down the road is averaged instead of flickering
    f_px = float(np.sqrt(abs(K[0, 0] * K[1, 1])))
    foot = t / f_px  # (n,) [m] lateral size of the pixel on the ground
    level = np.clip(np.rint(np.log2(np.maximum(foot / mip_base, 1e-6))), 0, n_levels - 1).astype(np.int64)
    levels = tuple((k, np.flatnonzero(level == k)) for k in range(n_levels) if np.any(level == k))
    fog = (1.0 - np.exp(-t * norms[rows, cols] / light.fog_distance)).astype(np.float32)[:, None]
    elev = dz / norms
    low_rows, low_cols = np.nonzero((elev >= 0) & (elev < np.sin(_SKYLINE_MAX)))
    low = (low_rows, low_cols, rays[low_rows, low_cols], elev[low_rows, low_cols])
    out = _ViewGeometry(sky, depth, t_map, rows, cols, rays[rows, cols], t, fog, levels, *low)
    for a in (out.sky, out.depth, out.t_map, out.rows, out.cols, out.rays, out.t, out.fog, *low):
        a.setflags(write=False)
    return out


_SKYLINE_MAX = np.deg2rad(4.0)  # [rad] highest elevation the skyline reaches
_SKYLINE_BINS = 3600  # azimuth resolution of the skyline profile (0.1 deg)


@lru_cache(maxsize=8)
def _skyline_profile(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """-> (sine of the skyline height per azimuth bin (B,), RGB per bin (B, 3) float32): blocks and trees."""
    rng = np.random.default_rng(seed)
    height = np.zeros(_SKYLINE_BINS)
    colour = np.zeros((_SKYLINE_BINS, 3), dtype=np.float32)
    # a band of tree tops: smooth noise between 0.4 and 1.4 deg
    knots = rng.uniform(0.4, 1.4, size=73)
    trees = np.deg2rad(np.interp(np.arange(_SKYLINE_BINS), np.linspace(0, _SKYLINE_BINS, 73), knots))
    trees += np.deg2rad(0.08) * rng.standard_normal(_SKYLINE_BINS)
    height[:] = trees
    colour[:] = (84, 104, 80)
    # buildings: blocks of random width and height, with gaps
    b = 0
    while b < _SKYLINE_BINS:
        width = int(rng.integers(8, 40))
        if rng.random() < 0.55:
            top = np.deg2rad(rng.uniform(0.8, 3.8))
            sl = slice(b, min(b + width, _SKYLINE_BINS))
            higher = top > height[sl]
            height[sl] = np.maximum(height[sl], top)
            shade = rng.uniform(0.75, 1.1)
            grey = np.asarray((150, 154, 164), np.float32) * shade
            colour[sl][higher] = grey
        b += width + int(rng.integers(0, 25))
    return np.sin(height), colour


def _skyline(colour: np.ndarray, geo: _ViewGeometry, R: np.ndarray, light: Lighting) -> None:
    """Paint the distant skyline over the sky just above the horizon, hazy by distance."""
    if geo.low_rows.size == 0:
        return
    top, rgb = _skyline_profile(light.skyline_seed)
    az = np.arctan2(geo.low_rays @ R[1], geo.low_rays @ R[0])  # (m,) [rad] world azimuth of the rays
    b = ((az + np.pi) / (2 * np.pi) * _SKYLINE_BINS).astype(np.int64) % _SKYLINE_BINS
    under = geo.low_elev < top[b]
    if not under.any():
        return
    haze = np.asarray(light.haze, np.float32)
    col = rgb[b[under]] * 0.55 + haze * 0.45  # far away: half haze
    colour[geo.low_rows[under], geo.low_cols[under]] = col


def _ground(ground: GroundRaster, geo: _ViewGeometry, R: np.ndarray, o: np.ndarray, light: Lighting, colour):
    """Write the ground colours of the pixels whose ray meets z = 0 into `colour` (H, W, 3)."""
    if geo.t.size == 0:
        return
    x = o[0] + geo.t * (geo.rays @ R[0])  # (n,) [m] world x of the ground hit
    y = o[1] + geo.t * (geo.rays @ R[1])
    levels = ground.packed
    texels = np.empty(geo.t.shape[0], dtype=np.uint32)  # (n,) packed RGBA
    x0, y0 = ground.origin
    for k, sel in geo.levels:
        k = min(k, len(levels) - 1)
        flat, h, w = levels[k]
        rk = ground.resolution * (2**k)
        c = np.floor((x[sel] - x0) / rk).astype(np.int64)
        r = np.floor((y0 - y[sel]) / rk).astype(np.int64)
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        texels[sel] = flat.take(np.where(inside, r * w + c, h * w))  # the last texel: outside colour
    out = texels.view(np.uint8).reshape(-1, 4)[:, :3].astype(np.float32)  # (n, 3)
    if light.ground_brightness != 1.0:
        out *= light.ground_brightness
    colour[geo.rows, geo.cols] = out + (np.asarray(light.haze, np.float32) - out) * geo.fog


def _face_shades(yaw: float, light: Lighting) -> np.ndarray:
    """(6,) brightness of the faces FACE_FRONT..FACE_BOTTOM of a box with heading `yaw`."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    normals = np.zeros((6, 3))
    normals[FACE_FRONT] = (cy, sy, 0.0)
    normals[FACE_BACK] = (-cy, -sy, 0.0)
    normals[FACE_LEFT] = (-sy, cy, 0.0)
    normals[FACE_RIGHT] = (sy, -cy, 0.0)
    normals[FACE_TOP] = (0.0, 0.0, 1.0)
    normals[FACE_BOTTOM] = (0.0, 0.0, -1.0)
    sun = np.asarray(light.sun, dtype=np.float64)
    sun = sun / np.linalg.norm(sun)
    fill = np.array([-sun[0], -sun[1], 0.3])
    fill = fill / np.linalg.norm(fill)
    return (
        light.ambient
        + light.sun_strength * np.maximum(normals @ sun, 0)
        + light.fill_strength * np.maximum(normals @ fill, 0)
    )


def _corners(boxes: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """(N, 8, 3) world corners of box rows (N, 7); `grow` [m] widens the footprint (shadow rectangles)."""
    x, y, z, ln, w, h, yaw = boxes.T
    sx = np.array([1, 1, -1, -1, 1, 1, -1, -1]) * 0.5
    sy = np.array([1, -1, -1, 1, 1, -1, -1, 1]) * 0.5
    sz = np.array([1, 1, 1, 1, -1, -1, -1, -1]) * 0.5
    ax = sx[None] * ln[:, None] + np.sign(sx)[None] * grow  # (N, 8) [m] box frame
    ay = sy[None] * w[:, None] + np.sign(sy)[None] * grow
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    return np.stack(
        [x[:, None] + c * ax - s * ay, y[:, None] + s * ax + c * ay, z[:, None] + sz[None] * h[:, None]], -1
    )


BOX_EDGES = np.array(
    [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
)
QUAD_EDGES = np.array([(0, 1), (1, 2), (2, 3), (3, 0)])


def _regions(
    pts: np.ndarray, edges: np.ndarray, R, o, K, near, width, height
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel rectangles covering convex point sets (N, M, 3) with their edges (E, 2), clipped at z = near.

    -> ((N, 4) rectangles (u0, v0, u1, v1), u1 <= u0 when out of view; (N,) [m] the smallest camera depth
    of each set, at least `near`: no surface inside it is nearer).
    """
    cam = (pts - o) @ R  # (N, M, 3) camera frame
    z = cam[..., 2]
    out = np.zeros((pts.shape[0], 4), dtype=np.int64)
    for n in np.flatnonzero(z.max(axis=1) >= near):
        p = cam[n]
        if z[n].min() < near:  # crosses the near plane: keep the part in front, edges cut at z = near
            a, b = p[edges[:, 0]], p[edges[:, 1]]
            cut = (a[:, 2] - near) * (b[:, 2] - near) < 0
            f = (near - a[cut, 2]) / (b[cut, 2] - a[cut, 2])
            p = np.concatenate([p[p[:, 2] >= near], a[cut] + f[:, None] * (b[cut] - a[cut])])
        uvw = p @ K.T
        uv = uvw[:, :2] / uvw[:, 2:3]  # (M', 2) [px]
        lo = np.clip(np.floor(uv.min(axis=0)) - 1, 0, [width, height])
        hi = np.clip(np.ceil(uv.max(axis=0)) + 1, 0, [width, height])
        out[n] = (lo[0], lo[1], hi[0], hi[1])
    return out, np.maximum(z.min(axis=1), near)


def render_layers(
    ground: GroundRaster,
    boxes: np.ndarray,
    classes: Sequence[str],
    K: np.ndarray,
    cam_to_world: np.ndarray,
    width: int,
    height: int,
    *,
    instance_ids: Sequence | None = None,
    lighting: Lighting = DEFAULT_LIGHTING,
    near: float = 0.05,
    shadows: bool = True,
) -> CameraRender:
    """Render one camera, keeping depth and the per-pixel agent index (arguments as `render_camera`)."""
    boxes, K, T = _validate(boxes, classes, K, cam_to_world, width, height, instance_ids)
    width, height = int(width), int(height)
    styles = [style_for(c) for c in classes]
    R, o = T[:3, :3], T[:3, 3]
    rays, _ = _camera_rays(K.tobytes(), width, height)
    geo = _view_geometry(
        K.tobytes(),
        width,
        height,
        np.round(R[2], 12).tobytes(),
        round(float(o[2]), 9),
        ground.resolution,
        ground.mip_levels,
        lighting,
    )

    colour = geo.sky.copy()  # (H, W, 3) float32
    if lighting.skyline:
        _skyline(colour, geo, R, lighting)
    depth = geo.depth.copy()  # (H, W) float32 [m]
    agent = np.full((height, width), -1, dtype=np.int32)
    _ground(ground, geo, R, o, lighting, colour)
    if len(boxes) == 0:
        return CameraRender(np.clip(colour + 0.5, 0, 255).astype(np.uint8), depth, agent)

    casts = np.zeros(len(boxes), dtype=bool)
    if shadows:
        casts = (boxes[:, 2] - 0.5 * boxes[:, 5]) < 0.5
        foot = _corners(boxes, lighting.shadow_margin)[:, 4:] * [1.0, 1.0, 0.0]  # (N, 4, 3) on z = 0
        shadow_regions, _ = _regions(foot, QUAD_EDGES, R, o, K, near, width, height)
        for i in np.flatnonzero(casts):
            u0, v0, u1, v1 = shadow_regions[i]
            if u1 > u0 and v1 > v0:
                _contact_shadow(colour, geo.t_map, rays, R, o, (v0, v1, u0, u1), boxes[i], lighting)

    # each agent as its drawn part boxes (most agents: one), culled against the view as a whole
    agent_regions, _ = _regions(_corners(boxes), BOX_EDGES, R, o, K, near, width, height)  # (N, 4)
    in_view = (agent_regions[:, 2] > agent_regions[:, 0]) & (agent_regions[:, 3] > agent_regions[:, 1])
    drawn = [(p, st, lift, i) for i in np.flatnonzero(in_view) for p, st, lift in parts(styles[i], boxes[i])]
    if not drawn:
        return CameraRender(np.clip(colour + 0.5, 0, 255).astype(np.uint8), depth, agent)
    part_boxes = np.stack([d[0] for d in drawn])  # (M, 7)
    regions, z_min = _regions(_corners(part_boxes), BOX_EDGES, R, o, K, near, width, height)  # (M, 4), (M,)

    # front to back: pixels already nearer than a box's nearest corner are never ray-tested against it
    visible = (regions[:, 2] > regions[:, 0]) & (regions[:, 3] > regions[:, 1])
    for k in sorted(np.flatnonzero(visible), key=lambda k: z_min[k]):
        x, y, z, ln, w, h, yaw = part_boxes[k]
        _, part_style, lift, i = drawn[k]
        u0, v0, u1, v1 = regions[k]
        rr, cc = np.nonzero(depth[v0:v1, u0:u1] > z_min[k])  # candidate pixels of the rectangle
        if rr.size == 0:
            continue
        rr, cc = rr + v0, cc + u0
        cy, sy = np.cos(yaw), np.sin(yaw)
        ox, oy, oz = o[0] - x, o[1] - y, o[2] - z
        ob = np.array([cy * ox + sy * oy, -sy * ox + cy * oy, oz])  # camera centre in the box frame
        if np.all(np.abs(ob) < [0.5 * ln, 0.5 * w, 0.5 * h]):
            continue  # the camera is inside this box: nothing of it is drawn
        # camera rays straight into the box frame: world = R @ ray, box = Rz(-yaw) @ world
        Rb = np.array([[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ R
        db = Rb @ rays[rr, cc].T  # (3, m): rows are the box-frame x, y, z of the rays
        half = np.array([[0.5 * ln], [0.5 * w], [0.5 * h]])
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / db
            ta = (-half - ob[:, None]) * inv
            tb = (half - ob[:, None]) * inv
        tmin = np.minimum(ta, tb)  # (3, m) slab entry per axis
        tmax = np.maximum(ta, tb)
        tnear = np.maximum(np.maximum(tmin[0], tmin[1]), tmin[2])  # nan only on exact slab planes: no hit
        tfar = np.minimum(np.minimum(tmax[0], tmax[1]), tmax[2])
        hit = (tnear <= tfar) & (tnear > near) & (tnear < depth[rr, cc])
        if not hit.any():
            continue
        rr, cc, tn, tmin, dbh = rr[hit], cc[hit], tnear[hit], tmin[:, hit], db[:, hit]  # dbh: (3, n)
        axis = np.where(tmin[0] == tn, 0, np.where(tmin[1] == tn, 1, 2))  # (n,) entry axis: 0 x, 1 y, 2 z
        positive = dbh[axis, np.arange(rr.size)] > 0  # moving along +axis: enters through the negative face
        face = np.where(
            axis == 0,
            np.where(positive, FACE_BACK, FACE_FRONT),
            np.where(
                axis == 1,
                np.where(positive, FACE_RIGHT, FACE_LEFT),
                np.where(positive, FACE_BOTTOM, FACE_TOP),
            ),
        )
        local = (ob[:, None] + tn[None, :] * dbh).T  # (n, 3) [m] hit point in the box frame
        tint = 1.0 if instance_ids is None else _tint(instance_ids[i])
        col, keep, glow = surface(part_style, face, local, (ln, w, h), tint, lift)
        if not keep.all():
            rr, cc, tn, face, axis, col, glow = (a[keep] for a in (rr, cc, tn, face, axis, col, glow))
            dbh = dbh[:, keep]
        ray_len = np.sqrt((dbh * dbh).sum(axis=0))  # (n,) length of the z = 1 rays
        # faces turned towards the viewer are a little brighter, so adjacent faces never look alike
        facing = np.abs(dbh[axis, np.arange(axis.size)]) / ray_len  # (n,) cosine to the face normal
        shade = _face_shades(yaw, lighting)[face] + lighting.view_strength * facing  # (n,)
        col *= np.where(glow, 1.0, shade).astype(np.float32)[:, None]
        col = _fog(col, tn * ray_len, lighting)
        colour[rr, cc] = col
        depth[rr, cc] = tn
        agent[rr, cc] = i

    image = np.clip(colour + 0.5, 0, 255).astype(np.uint8)
    return CameraRender(image=image, depth=depth, agent=agent)


def _contact_shadow(colour, t_map, rays, R, o, region, box, light: Lighting) -> None:
    """Darken the ground under and just around a box's footprint, soft at the edge (before agents are drawn)."""
    v0, v1, u0, u1 = region
    x, y, _, ln, w, _, yaw = box
    t = t_map[v0:v1, u0:u1]  # (h', w') [m], nan where the ray misses the ground
    d = rays[v0:v1, u0:u1] @ R[:2].T  # (h', w', 2) world x, y of the rays
    qx, qy = o[0] + t * d[..., 0] - x, o[1] + t * d[..., 1] - y
    c, s = np.cos(yaw), np.sin(yaw)
    ex = np.maximum(np.abs(c * qx + s * qy) - 0.5 * ln, 0.0)
    ey = np.maximum(np.abs(-s * qx + c * qy) - 0.5 * w, 0.0)
    with np.errstate(invalid="ignore"):
        k = np.clip(1.0 - np.hypot(ex, ey) / light.shadow_margin, 0.0, 1.0)
    k = np.nan_to_num(k)  # no ground, no shadow
    colour[v0:v1, u0:u1] *= (1.0 - light.shadow_darkness * k)[..., None].astype(np.float32)


def render_camera(
    ground: GroundRaster,
    boxes: np.ndarray,
    classes: list[str],
    K: np.ndarray,
    cam_to_world: np.ndarray,
    width: int,
    height: int,
    *,
    supersample: int = 1,
    **options,
) -> np.ndarray:
    """Render one camera image.

    ground: the world's ground raster; boxes: (N, 7) world frame x, y, z_centre, l, w, h [m], yaw [rad]
    (counter-clockwise from +x; extra columns such as velocities are ignored); classes: N nuScenes category
    names ("vehicle.car", "human.pedestrian.adult", ...) or detection-class names; K: (3, 3) intrinsics for
    this width / height; cam_to_world: (4, 4), nuScenes camera convention (x right, y down, z forward).
    supersample: render s x s rays per pixel and average them (anti-aliased edges, s^2 times the work).
    options: instance_ids (N stable ids: per-instance shade), lighting (`Lighting`), near [m], shadows (bool).
    Returns the (height, width, 3) uint8 RGB image.
    """
    if int(supersample) != supersample or supersample < 1:
        raise ValueError(f"supersample must be a positive integer, got {supersample}")
    s = int(supersample)
    if s == 1:
        return render_layers(ground, boxes, classes, K, cam_to_world, width, height, **options).image
    Ks = np.diag([float(s), float(s), 1.0]) @ np.asarray(
        K, dtype=np.float64
    )  # pixel (u, v) -> s x s sub-pixels
    big = render_layers(
        ground, boxes, classes, Ks, cam_to_world, int(width) * s, int(height) * s, **options
    ).image
    blocks = big.reshape(int(height), s, int(width), s, 3).astype(np.float32).mean(axis=(1, 3))
    return np.clip(blocks + 0.5, 0, 255).astype(np.uint8)
