"""Top-down colour raster of the synthetic world's ground: road, off-road, lane paint, zebra crossings.

The camera renderer (`vad.synth.render`) intersects each pixel's ray with the ground plane z = 0 and looks
the colour up in this raster, so everything painted on the ground is drawn once here, in world metres.

Pixel convention (image-like, north up, like the devkit's map masks viewed as a picture):
    `origin = (x0, y0)` is the world position [m] of the *outer top-left corner* of pixel (row 0, col 0);
    pixel (row r, col c) covers x in [x0 + c * res, x0 + (c + 1) * res) and y in (y0 - (r + 1) * res, y0 - r * res];
    its centre is (x0 + (c + 0.5) * res, y0 - (r + 0.5) * res).
So columns grow with +x (east) and rows grow with -y (south); `bounds` = (x0, y0 - H * res, x0 + W * res, y0).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property

import numpy as np

MARKING_STYLES = ("solid_white", "dashed_white", "solid_yellow")

# colours [RGB 0-255]; noise amplitudes are in the same units
ASPHALT = (78, 78, 82)
SIDEWALK = (150, 146, 138)
GRASS = (88, 112, 62)
PAINT_WHITE = (226, 226, 220)
PAINT_YELLOW = (222, 178, 40)


class Surface(IntEnum):
    """What covers a ground pixel (`GroundRaster.surface`); paint wins over what lies beneath it."""

    OFF_ROAD = 0
    SIDEWALK = 1
    ROAD = 2
    WHITE_PAINT = 3  # white lines and zebra stripes
    YELLOW_PAINT = 4


_BASE = np.array([GRASS, SIDEWALK, ASPHALT, PAINT_WHITE, PAINT_YELLOW], np.float32)  # (5, 3) by Surface
_BLOTCH = np.array([10.0, 6.0, 7.0, 7.0, 7.0], np.float32)  # (5,) blotch amplitude by Surface
_GRAIN = np.array([6.0, 4.0, 5.0, 5.0, 5.0], np.float32)  # (5,) grain amplitude by Surface


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality and hashing
class GroundRaster:
    """A top-down (H, W, 3) uint8 colour image of the ground plane z = 0 (pixel convention: module doc)."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    origin: tuple[float, float]  # (x0, y0) [m] world position of the top-left corner of pixel (0, 0)
    resolution: float  # [m/px] side of one (square) pixel
    outside_colour: tuple[int, int, int] = GRASS  # RGB seen where a ray meets the ground outside the raster
    mip_levels: int = 6  # number of 2x-downsampled levels the renderer may use against aliasing
    surface: np.ndarray | None = None  # (H, W) uint8 `Surface` codes, where known (tests, checks)

    def __post_init__(self) -> None:
        img = self.image
        if not (
            isinstance(img, np.ndarray) and img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
        ):
            raise ValueError(
                f"GroundRaster.image must be an (H, W, 3) uint8 array, got "
                f"{getattr(img, 'shape', type(img))} {getattr(img, 'dtype', '')}"
            )
        if img.shape[0] < 1 or img.shape[1] < 1:
            raise ValueError(f"GroundRaster.image is empty: shape {img.shape}")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(
                f"GroundRaster.resolution must be a positive number of m/px, got {self.resolution}"
            )
        if len(self.origin) != 2 or not np.all(np.isfinite(self.origin)):
            raise ValueError(
                f"GroundRaster.origin must be two finite numbers (x0, y0) [m], got {self.origin}"
            )
        if self.surface is not None and (
            self.surface.shape != img.shape[:2] or self.surface.dtype != np.uint8
        ):
            raise ValueError(
                f"GroundRaster.surface must be (H, W) uint8 like the image, got {self.surface.shape}"
            )
        if self.mip_levels < 1:
            raise ValueError(f"GroundRaster.mip_levels must be >= 1, got {self.mip_levels}")

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [m] covered by the raster."""
        h, w = self.image.shape[:2]
        x0, y0 = self.origin
        return (x0, y0 - h * self.resolution, x0 + w * self.resolution, y0)

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world (x, y) [m] -> (..., 2) continuous (col, row) [px]; pixel (r, c) spans [c, c+1) x [r, r+1)."""
        xy = np.asarray(xy, dtype=np.float64)
        col = (xy[..., 0] - self.origin[0]) / self.resolution
        row = (self.origin[1] - xy[..., 1]) / self.resolution
        return np.stack([col, row], axis=-1)

    def colour_at(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world (x, y) [m] -> (..., 3) uint8 colour of the containing pixel (outside: `outside_colour`)."""
        cr = np.floor(self.world_to_pixel(xy)).astype(np.int64)
        h, w = self.image.shape[:2]
        inside = (cr[..., 0] >= 0) & (cr[..., 0] < w) & (cr[..., 1] >= 0) & (cr[..., 1] < h)
        out = np.empty(cr.shape[:-1] + (3,), dtype=np.uint8)
        out[...] = self.outside_colour
        out[inside] = self.image[cr[..., 1][inside], cr[..., 0][inside]]
        return out

    @cached_property
    def pyramid(self) -> tuple[np.ndarray, ...]:
        """Level 0 is `image`; level k is the 2^k x 2^k box-filtered image (uint8 (H_k, W_k, 3))."""
        levels = [self.image]
        for _ in range(1, self.mip_levels):
            prev = levels[-1]
            h, w = prev.shape[0] // 2, prev.shape[1] // 2
            if h < 1 or w < 1:
                break
            p = prev[: 2 * h, : 2 * w].astype(np.uint16)
            s = p[0::2, 0::2] + p[1::2, 0::2] + p[0::2, 1::2] + p[1::2, 1::2] + 2  # +2: round to nearest
            levels.append((s // 4).astype(np.uint8))
        return tuple(levels)

    @cached_property
    def packed(self) -> tuple[tuple[np.ndarray, int, int], ...]:
        """The pyramid as flat packed texels for fast lookups (see `_packed_levels`)."""
        return _packed_levels(self)


def _packed_levels(raster: GroundRaster) -> tuple[tuple[np.ndarray, int, int], ...]:
    """Per mip level: (flat (H_k * W_k + 1,) uint32 RGBA-packed texels with the outside colour last, H_k, W_k).

    One 4-byte gather per pixel is faster than gathering three bytes per pixel from an (H, W, 3) image.
    """
    out = []
    for img in raster.pyramid:
        h, w = img.shape[:2]
        rgba = np.zeros((h * w + 1, 4), dtype=np.uint8)
        rgba[:-1, :3] = img.reshape(-1, 3)
        rgba[-1, :3] = raster.outside_colour
        out.append((rgba.view(np.uint32).reshape(-1), h, w))
    return tuple(out)


def _check_polyline(arr: np.ndarray, what: str, index: int, min_points: int) -> np.ndarray:
    a = np.asarray(arr, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] < 2 or a.shape[0] < min_points:
        raise ValueError(
            f"{what}[{index}] must be an (N >= {min_points}, 2) array of world metres, got shape {a.shape}"
        )
    a = a[:, :2]
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}[{index}] contains non-finite coordinates")
    return a


def _dashes(line: np.ndarray, dash: float, gap: float) -> list[np.ndarray]:
    """Split a polyline (N, 2) [m] into dash pieces of `dash` metres separated by `gap` metres, by arc length."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])  # (N,) arc length [m]
    total = float(s[-1])
    pieces = []
    start = 0.0
    while start < total:
        end = min(start + dash, total)
        inner = (s > start) & (s < end)
        ss = np.concatenate([[start], s[inner], [end]])
        xs = np.interp(ss, s, line[:, 0])
        ys = np.interp(ss, s, line[:, 1])
        pieces.append(np.stack([xs, ys], axis=1))
        start += dash + gap
    return pieces


def fill_polygon(
    mask: np.ndarray, rings: list[np.ndarray], origin: tuple[float, float], resolution: float
) -> None:
    """Set to True the pixels of `mask` (H, W) whose centres lie inside the polygon (even-odd rule).

    rings: the exterior and any holes, each (N, 2) world metres (closing point optional); origin / resolution
    as in GroundRaster. Exact at pixel centres (a scanline fill), unlike integer-vertex polygon drawing.
    """
    h, w = mask.shape
    if sum(len(r) for r in rings) < 3 or h == 0 or w == 0:
        return
    starts, ends = [], []
    for r in rings:
        r = np.asarray(r, np.float64)[:, :2]
        starts.append(r)
        ends.append(np.roll(r, -1, axis=0))
    a, b = np.concatenate(starts), np.concatenate(ends)  # (E, 2) edge end points [m]
    ax, ay = (a[:, 0] - origin[0]) / resolution, (origin[1] - a[:, 1]) / resolution  # (E,) [px] col, row
    bx, by = (b[:, 0] - origin[0]) / resolution, (origin[1] - b[:, 1]) / resolution
    r_lo = max(int(np.ceil(min(ay.min(), by.min()) - 0.5)), 0)
    r_hi = min(int(np.floor(max(ay.max(), by.max()) - 0.5)) + 1, h)
    c_lo = max(int(np.floor(min(ax.min(), bx.min()))), 0)
    c_hi = min(int(np.ceil(max(ax.max(), bx.max()))) + 1, w)
    if r_hi <= r_lo or c_hi <= c_lo:
        return
    for r0 in range(r_lo, r_hi, 512):  # row chunks bound the (rows, edges) work arrays
        yc = np.arange(r0, min(r0 + 512, r_hi)) + 0.5  # (R,) [px] row centres
        cross = (ay[None] <= yc[:, None]) != (by[None] <= yc[:, None])  # (R, E) half-open: no double counts
        ri, ei = np.nonzero(cross)
        xc = ax[ei] + (yc[ri] - ay[ei]) * (bx[ei] - ax[ei]) / (by[ei] - ay[ei])  # (n,) [px] crossing column
        col = np.clip(np.ceil(xc - 0.5).astype(np.int64) - c_lo, 0, c_hi - c_lo)  # first pixel centre past it
        toggles = np.zeros((yc.size, c_hi - c_lo + 1), dtype=np.int32)
        np.add.at(toggles, (ri, col), 1)
        inside = (np.cumsum(toggles, axis=1) & 1)[:, :-1].astype(bool)
        mask[r0 : r0 + yc.size, c_lo:c_hi] |= inside


def _fill_shape(mask: np.ndarray, geom, origin, resolution) -> None:
    """Fill a shapely (Multi)Polygon, holes included, into `mask`."""
    for g in getattr(geom, "geoms", [geom]):
        if g.is_empty or g.geom_type != "Polygon":
            continue
        rings = [np.asarray(g.exterior.coords)[:-1]] + [np.asarray(i.coords)[:-1] for i in g.interiors]
        fill_polygon(mask, rings, origin, resolution)


def _value_noise(rng: np.random.Generator, h: int, w: int, cell_px: int) -> np.ndarray:
    """Smooth (H, W) float32 noise in about [-1, 1] with features of ~`cell_px` pixels (bilinear upsampling)."""
    from PIL import Image  # optional heavy import kept local

    gh, gw = max(2, h // cell_px + 2), max(2, w // cell_px + 2)
    coarse = rng.uniform(-1.0, 1.0, size=(gh, gw)).astype(np.float32)
    up = Image.fromarray(coarse, mode="F").resize((gw * cell_px, gh * cell_px), Image.BILINEAR)
    return np.asarray(up, dtype=np.float32)[:h, :w]


def rasterize_ground(
    drivable: list[np.ndarray],
    crossings: list[np.ndarray],
    markings: list[tuple[np.ndarray, str]],
    bounds: tuple[float, float, float, float],
    resolution: float = 0.1,
    *,
    seed: int = 0,
    sidewalk_width: float = 2.5,  # [m] light kerb-side band around the drivable area
    line_width: float = 0.15,  # [m] painted dividers
    edge_line_width: float = 0.2,  # [m] solid white road-edge lines
    dash_length: float = 3.0,  # [m]
    dash_gap: float = 5.0,  # [m]
    stripe_width: float = 0.5,  # [m] zebra stripe (and gap) width across the crossing
) -> GroundRaster:
    """Paint the ground of a world into a top-down colour raster.

    drivable / crossings: polygons as (N, 2) world metres (x, y); markings: (polyline (N, 2) [m], style) with
    style one of MARKING_STYLES; bounds = (xmin, ymin, xmax, ymax) [m]; resolution [m/px]. Deterministic for
    `seed` (the seed only drives the texture noise).
    """
    from shapely.geometry import LineString, Polygon
    from shapely.ops import unary_union

    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    if not (xmax > xmin and ymax > ymin and np.all(np.isfinite(bounds))):
        raise ValueError(
            f"bounds must be finite (xmin, ymin, xmax, ymax) with xmax > xmin, ymax > ymin, got {bounds}"
        )
    if not (resolution > 0 and np.isfinite(resolution)):
        raise ValueError(f"resolution must be a positive number of m/px, got {resolution}")
    w = int(np.ceil((xmax - xmin) / resolution))
    h = int(np.ceil((ymax - ymin) / resolution))
    if w * h > 400_000_000:
        raise ValueError(
            f"ground raster of {w}x{h} px is too large: shrink bounds {bounds} or coarsen resolution"
        )
    origin = (xmin, ymax)

    drivable = [_check_polyline(p, "drivable", i, 3) for i, p in enumerate(drivable)]
    crossings = [_check_polyline(p, "crossings", i, 3) for i, p in enumerate(crossings)]
    checked_marks = []
    for i, item in enumerate(markings):
        if not (isinstance(item, tuple | list) and len(item) == 2):
            raise ValueError(
                f"markings[{i}] must be a (polyline (N, 2), style) pair, got {type(item).__name__}"
            )
        line, style = item
        if style not in MARKING_STYLES:
            raise ValueError(
                f"markings[{i}] has unknown style {style!r}; valid styles: {', '.join(MARKING_STYLES)}"
            )
        checked_marks.append((_check_polyline(line, "markings", i, 2), style))

    # --- region masks (H, W) bool, exact at pixel centres --------------------------------------------------
    road_m = np.zeros((h, w), dtype=bool)
    for poly in drivable:
        fill_polygon(road_m, [poly], origin, resolution)
    side_m = np.zeros((h, w), dtype=bool)
    if drivable and sidewalk_width > 0:
        grown = unary_union([Polygon(p).buffer(0) for p in drivable]).buffer(sidewalk_width, join_style=2)
        _fill_shape(side_m, grown, origin, resolution)  # courtyards enclosed by roads stay grass (holes)
        side_m &= ~road_m
    white_m = np.zeros((h, w), dtype=bool)
    yellow_m = np.zeros((h, w), dtype=bool)
    for line, style in checked_marks:
        if style == "solid_yellow":
            _fill_shape(yellow_m, LineString(line).buffer(0.5 * line_width, cap_style=2), origin, resolution)
        elif style == "solid_white":
            _fill_shape(
                white_m, LineString(line).buffer(0.5 * edge_line_width, cap_style=2), origin, resolution
            )
        else:
            for piece in _dashes(line, dash_length, dash_gap):
                if len(piece) >= 2 and np.ptp(piece, axis=0).max() > 0:
                    _fill_shape(
                        white_m, LineString(piece).buffer(0.5 * line_width, cap_style=2), origin, resolution
                    )
    for poly in crossings:
        _paint_zebra(white_m, poly, origin, resolution, stripe_width)

    surface = np.full((h, w), Surface.OFF_ROAD, dtype=np.uint8)
    surface[side_m] = Surface.SIDEWALK
    surface[road_m] = Surface.ROAD
    surface[white_m] = Surface.WHITE_PAINT
    surface[yellow_m] = Surface.YELLOW_PAINT
    del road_m, side_m, white_m, yellow_m

    # --- colours with texture noise, per surface through small look-up tables (memory: a few (H, W) arrays)
    rng = np.random.default_rng(seed)
    patches = _value_noise(rng, h, w, max(2, round(3.0 / resolution)))  # (H, W) ~3 m blotches in [-1, 1]
    shade = patches * _BLOTCH[surface]  # (H, W) brightness offset [RGB units]
    fine = rng.standard_normal(size=(h, w), dtype=np.float32)  # (H, W) per-pixel grain
    fine *= _GRAIN[surface]
    shade += fine
    del fine
    paint = surface >= Surface.WHITE_PAINT
    wear = 0.85 + 0.15 * np.clip(patches[paint], -1.0, 1.0)  # worn paint, same blotches as the asphalt
    image = np.empty((h, w, 3), dtype=np.uint8)
    for ch in range(3):
        value = _BASE[surface, ch] + shade  # (H, W)
        value[paint] = _BASE[surface[paint], ch] * wear + 0.3 * shade[paint]
        np.clip(value, 0, 255, out=value)
        image[..., ch] = value
    return GroundRaster(image=image, origin=origin, resolution=float(resolution), surface=surface)


def _paint_zebra(out: np.ndarray, poly: np.ndarray, origin, resolution: float, stripe_width: float) -> None:
    """Set `out` (H, W) bool to True on the white stripes of one crossing polygon (N, 2) [m].

    The stripes run parallel to the polygon's short side (the traffic direction) and repeat along its long
    side (the walking direction), as on a zebra crossing; the first stripe starts at a corner.
    """
    from shapely.geometry import Polygon

    h, w = out.shape
    c_lo = int(np.clip(np.floor((poly[:, 0].min() - origin[0]) / resolution), 0, w))
    c_hi = int(np.clip(np.ceil((poly[:, 0].max() - origin[0]) / resolution) + 1, 0, w))
    r_lo = int(np.clip(np.floor((origin[1] - poly[:, 1].max()) / resolution), 0, h))
    r_hi = int(np.clip(np.ceil((origin[1] - poly[:, 1].min()) / resolution) + 1, 0, h))
    inside = np.zeros((r_hi - r_lo, c_hi - c_lo), dtype=bool)  # the crossing's bounding crop
    fill_polygon(inside, [poly], (origin[0] + c_lo * resolution, origin[1] - r_lo * resolution), resolution)
    rows, cols = np.nonzero(inside)
    rows, cols = rows + r_lo, cols + c_lo
    if rows.size == 0:
        return
    rect = np.asarray(Polygon(poly).minimum_rotated_rectangle.exterior.coords)[:4]  # (4, 2) [m]
    e1, e2 = rect[1] - rect[0], rect[2] - rect[1]
    axis = e1 if np.linalg.norm(e1) >= np.linalg.norm(e2) else e2  # walking direction
    axis = axis / max(np.linalg.norm(axis), 1e-9)
    x = origin[0] + (cols + 0.5) * resolution  # (n,) [m] pixel centres
    y = origin[1] - (rows + 0.5) * resolution
    u = (x - rect[0, 0]) * axis[0] + (y - rect[0, 1]) * axis[1]  # (n,) [m] along the walking direction
    u = u - u.min()
    stripe = np.floor(u / stripe_width).astype(np.int64) % 2 == 0
    out[rows[stripe], cols[stripe]] = True
