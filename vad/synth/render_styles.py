"""Class-distinguishable surface appearance of the rendered agents (colours, windows, wheels, lights, stripes).

The renderer (`vad.synth.render`) finds, for every pixel, which face of which oriented box it sees and where
on that face; this module turns (class, face, local hit point) into an unshaded RGB colour and a keep mask
(False = the ray passes by, e.g. beside a cone's taper or between a bicycle's wheels). Vehicles, barriers
and cones fill their GT box (cones taper inside it); people and two-wheelers are a few part boxes inside
theirs (`parts`), so a GT box projected into the image always covers the drawn agent.

Local box frame: x forward (along the heading), y left, z up, origin at the box centre; faces are numbered
FACE_* below. Colours are float RGB 0-255 before lighting.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from vad.conventions import DETECTION_CLASSES

FACE_FRONT, FACE_BACK, FACE_LEFT, FACE_RIGHT, FACE_TOP, FACE_BOTTOM = range(6)  # +x, -x, +y, -y, +z, -z

STYLE_NAMES = DETECTION_CLASSES + ("other",)

TROUSERS_RGB = (40, 46, 72)
SKIN_RGB = (222, 180, 150)

BASE_COLOUR = {  # RGB of each style's main surface
    "car": (40, 82, 192),
    "truck": (188, 36, 36),
    "construction_vehicle": (236, 150, 24),
    "bus": (236, 206, 48),
    "trailer": (92, 112, 96),
    "barrier": (205, 35, 35),
    "motorcycle": (124, 44, 156),
    "bicycle": (20, 162, 150),
    "pedestrian": (206, 48, 132),
    "traffic_cone": (255, 112, 0),
    "other": (128, 128, 128),
    # parts of the agents drawn as several boxes (`parts`)
    "pedestrian:leg": TROUSERS_RGB,
    "pedestrian:torso": (206, 48, 132),
    "pedestrian:head": SKIN_RGB,
    "bicycle:frame": (20, 162, 150),
    "motorcycle:frame": (124, 44, 156),
    "bicycle:rider": (14, 90, 84),
    "motorcycle:rider": (70, 26, 88),
    "helmet": (22, 22, 22),
}
GLASS = (34, 44, 60)
TYRE = (24, 24, 27)
HUB = (125, 125, 130)
HEADLIGHT = (246, 242, 205)
TAILLIGHT = (205, 22, 22)
WHITE = (236, 236, 232)
SKIN = SKIN_RGB
HAIR = (52, 36, 26)

_NUSCENES_PREFIXES = ("vehicle.", "human.", "movable_object.", "static_object.", "animal")

# nuScenes category -> detection class, as the devkit's `category_to_detection_name` maps them (a test checks
# the two agree; the devkit module itself is not imported here because it pulls in matplotlib, ~2 s)
CATEGORY_TO_DETECTION = {
    "movable_object.barrier": "barrier",
    "vehicle.bicycle": "bicycle",
    "vehicle.bus.bendy": "bus",
    "vehicle.bus.rigid": "bus",
    "vehicle.car": "car",
    "vehicle.construction": "construction_vehicle",
    "vehicle.motorcycle": "motorcycle",
    "human.pedestrian.adult": "pedestrian",
    "human.pedestrian.child": "pedestrian",
    "human.pedestrian.construction_worker": "pedestrian",
    "human.pedestrian.police_officer": "pedestrian",
    "movable_object.trafficcone": "traffic_cone",
    "vehicle.trailer": "trailer",
    "vehicle.truck": "truck",
}


@lru_cache(maxsize=256)
def style_for(category: str) -> str:
    """Style name of a nuScenes category ("vehicle.car", "human.pedestrian.adult", ...) or detection class.

    Categories outside the ten detection classes (animal, debris, bicycle rack, ...) get the plain "other" look.
    """
    if category in STYLE_NAMES:
        return category
    if category in CATEGORY_TO_DETECTION:
        return CATEGORY_TO_DETECTION[category]
    if category.startswith(_NUSCENES_PREFIXES):
        return "other"
    raise ValueError(
        f"unknown agent class {category!r}: expected a nuScenes category (e.g. 'vehicle.car', "
        f"'human.pedestrian.adult') or one of {', '.join(STYLE_NAMES)}"
    )


def _paint(col: np.ndarray, mask: np.ndarray, rgb) -> None:
    col[mask] = rgb


def _wheels(col, side, lx, zb, centres, r) -> None:
    """Dark tyres with grey hubs on the side faces; centres: forward positions [m], r: radius [m]."""
    for cx in centres:
        d2 = (lx - cx) ** 2 + (zb - r) ** 2
        _paint(col, side & (d2 < r * r), TYRE)
        _paint(col, side & (d2 < (0.45 * r) ** 2), HUB)


def _vehicle_lights(col, face, ly, zb, w, h, lamp_z) -> None:
    b = np.abs(ly) / (0.5 * w)
    band = (zb > lamp_z * h) & (zb < (lamp_z + 0.1) * h) & (b > 0.6) & (b < 0.92)
    _paint(col, (face == FACE_FRONT) & band, HEADLIGHT)
    _paint(col, (face == FACE_BACK) & band, TAILLIGHT)


def surface(
    style: str,
    face: np.ndarray,  # (n,) int FACE_*
    local: np.ndarray,  # (n, 3) [m] hit point in the box frame (centre origin)
    size: tuple[float, float, float],  # (ln, w, h) [m]
    tint: float = 1.0,  # brightness factor of this instance's main colour
    lift: float = 0.0,  # [m] height of this part's bottom above the agent's bottom (for the occlusion shade)
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """-> (colour (n, 3) float32 RGB 0-255 before lighting, keep (n,) bool, glow (n,) bool: lamps, unshaded)."""
    if style not in BASE_COLOUR:
        raise ValueError(f"unknown render style {style!r}; valid styles: {', '.join(STYLE_NAMES)}")
    ln, w, h = size
    lx, ly, lz = local[:, 0], local[:, 1], local[:, 2]
    zb = lz + 0.5 * h  # (n,) [m] height above the box bottom
    c = zb / max(h, 1e-6)  # (n,) height fraction 0..1
    n = face.shape[0]
    col = np.empty((n, 3), dtype=np.float32)
    col[:] = np.clip(np.asarray(BASE_COLOUR[style], np.float32) * tint, 0, 255)
    keep = np.ones(n, dtype=bool)
    side = (face == FACE_LEFT) | (face == FACE_RIGHT)
    ends = (face == FACE_FRONT) | (face == FACE_BACK)
    fn = _STYLE_FUNCS.get(style)
    if fn is not None:
        fn(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint)
    _paint(col, face == FACE_BOTTOM, (30, 30, 30))
    # cheap ambient occlusion: the lowest part of every body is a little darker
    glow = np.zeros(n, dtype=bool)  # lamps shine: neither occlusion nor face lighting darkens them
    for lamp in (HEADLIGHT, TAILLIGHT):
        glow |= np.all(col == np.asarray(lamp, np.float32), axis=1)
    lit = col[glow]
    col *= (0.72 + 0.28 * np.clip((zb + lift) / 0.35, 0.0, 1.0))[:, None]
    col[glow] = lit
    return col, keep, glow


def _car(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    cab0, cab1 = -0.30 * ln, 0.16 * ln  # [m] cabin span along the body
    win = (c > 0.55) & (c < 0.9)
    _paint(col, side & win & (lx > cab0) & (lx < cab1) & (np.abs(lx + 0.05 * ln) > 0.035 * ln), GLASS)
    _paint(col, ends & win & (np.abs(ly) < 0.42 * w), GLASS)
    roof = (face == FACE_TOP) & (lx > cab0) & (lx < cab1)
    col[roof] *= 0.85
    _paint(col, ends & (c < 0.14), (58, 58, 62))  # bumpers
    _paint(col, ends & (c < 0.2) & (np.abs(ly) > 0.68 * w / 2), TYRE)  # tyres seen from ahead / behind
    _vehicle_lights(col, face, ly, zb, w, h, 0.33)
    r = min(0.34, 0.22 * h)
    _wheels(col, side, lx, zb, (0.33 * ln, -0.33 * ln), r)


def _truck(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    cab = lx > 0.5 * ln - min(2.4, 0.35 * ln)  # cab at the front
    box_grey = np.asarray((206, 206, 200), np.float32)
    col[~cab & (face != FACE_BOTTOM)] = box_grey
    _paint(col, ~cab & (side | ends) & (c > 0.12) & (c < 0.2), BASE_COLOUR["truck"])
    win = (c > 0.6) & (c < 0.85)
    _paint(col, side & cab & win & (lx > 0.5 * ln - min(2.4, 0.35 * ln) + 0.3), GLASS)
    _paint(col, (face == FACE_FRONT) & win & (np.abs(ly) < 0.42 * w), GLASS)
    _vehicle_lights(col, face, ly, zb, w, h, 0.18)
    r = min(0.52, 0.16 * h)
    _wheels(col, side, lx, zb, (0.5 * ln - 1.2, -0.5 * ln + 1.3, -0.5 * ln + 2.5), r)


def _bus(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    win = (c > 0.5) & (c < 0.85) & (np.abs(lx) < 0.5 * ln - 0.5)
    pillar = np.mod(lx, 1.3) < 0.18
    _paint(col, side & win & ~pillar, GLASS)
    _paint(col, (face == FACE_FRONT) & (c > 0.42) & (c < 0.92) & (np.abs(ly) < 0.44 * w), GLASS)
    _paint(col, (face == FACE_BACK) & (c > 0.6) & (c < 0.85) & (np.abs(ly) < 0.4 * w), GLASS)
    _paint(col, (side | ends) & (c > 0.4) & (c < 0.46), WHITE)
    _vehicle_lights(col, face, ly, zb, w, h, 0.12)
    _wheels(col, side, lx, zb, (0.5 * ln - 2.3, -0.5 * ln + 2.8), min(0.5, 0.15 * h))


def _trailer(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    rib = (side & (np.mod(lx, 0.6) < 0.08)) | (ends & (np.mod(ly, 0.6) < 0.08))
    col[rib & (c > 0.15)] *= 0.7
    _paint(col, (face == FACE_BACK) & (c > 0.15) & (c < 0.22) & (np.abs(ly) > 0.6 * w / 2), TAILLIGHT)
    _wheels(col, side, lx, zb, (-0.5 * ln + 1.0, -0.5 * ln + 2.1), min(0.5, 0.15 * h))


def _construction(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    cab = lx > 0.5 * ln - 0.38 * ln
    win = (c > 0.6) & (c < 0.88)
    _paint(col, side & cab & win, GLASS)
    _paint(col, (face == FACE_FRONT) & win & (np.abs(ly) < 0.4 * w), GLASS)
    s = np.where(side, lx, ly)
    hazard = (side | ends) & (c < 0.16) & (np.mod(s + zb, 0.6) < 0.3)
    _paint(col, hazard, (20, 20, 20))
    _wheels(col, side, lx, zb, (0.32 * ln, -0.32 * ln), min(0.65, 0.2 * h))


def _barrier(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    s = np.where(side, lx, ly)
    stripe = (side | ends) & (np.mod(s + zb, 0.6) < 0.3)
    _paint(col, stripe, WHITE)
    _paint(col, face == FACE_TOP, (215, 215, 210))


def _ped_leg(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    _paint(col, c < 0.1, (25, 25, 25))  # shoes


def _ped_head(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    _paint(col, (face == FACE_BACK) | (face == FACE_TOP) | (c > 0.7), HAIR)


def _frame(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    """A two-wheeler below its rider: wheels, a frame bar and a seat block are solid, the rest see-through."""
    r = min(0.34, 0.5 * ln / 2.2, 0.45 * h)
    centres = (0.5 * ln - r, -0.5 * ln + r)
    _wheels(col, side, lx, zb, centres, r)
    wheel = np.zeros_like(keep)
    for cx in centres:
        wheel |= (lx - cx) ** 2 + (zb - r) ** 2 < r * r
    bar = (zb > 0.95 * r) & (zb < 0.95 * r + 0.12 * h) & (np.abs(lx) < 0.5 * ln - r)
    seat = (zb > r) & (np.abs(lx) < 0.22 * ln)
    keep &= ~(side & ~wheel & ~bar & ~seat)
    keep &= ~(ends & (np.abs(ly) > 0.35 * w))  # seen end-on: a thin upright profile
    _paint(col, ends & (zb < 1.8 * r), TYRE)
    lamp = (c > 0.72) & (c < 0.86) & (np.abs(ly) < 0.25 * w)
    _paint(col, (face == FACE_FRONT) & lamp, HEADLIGHT)
    _paint(col, (face == FACE_BACK) & lamp, TAILLIGHT)


# (part style, centre offset in the agent's box frame as fractions of (l, w, h), size as fractions)
_PARTS = {
    "pedestrian": (
        ("pedestrian:leg", (0.0, 0.24, -0.265), (0.45, 0.3, 0.47)),
        ("pedestrian:leg", (0.0, -0.24, -0.265), (0.45, 0.3, 0.47)),
        ("pedestrian:torso", (0.0, 0.0, 0.165), (0.6, 1.0, 0.39)),
        ("pedestrian:head", (0.0, 0.0, 0.43), (0.42, 0.4, 0.14)),
    ),
    "bicycle": (
        ("bicycle:frame", (0.0, 0.0, -0.22), (1.0, 0.3, 0.56)),
        ("bicycle:rider", (-0.08, 0.0, 0.2), (0.34, 0.9, 0.28)),
        ("helmet", (-0.02, 0.0, 0.41), (0.16, 0.4, 0.18)),
    ),
    "motorcycle": (
        ("motorcycle:frame", (0.0, 0.0, -0.22), (1.0, 0.45, 0.56)),
        ("motorcycle:rider", (-0.08, 0.0, 0.2), (0.34, 0.9, 0.28)),
        ("helmet", (-0.02, 0.0, 0.41), (0.16, 0.4, 0.18)),
    ),
}


def parts(style: str, box: np.ndarray) -> list[tuple[np.ndarray, str, float]]:
    """Boxes (7,) x, y, z, l, w, h, yaw drawn for one agent, each with its part style and its lift [m].

    Most agents are their own box; people and two-wheelers are a few smaller boxes inside their GT box
    (legs, torso, head; frame, rider, helmet), so their outline reads as a person or a rider.
    """
    spec = _PARTS.get(style)
    if spec is None:
        return [(box, style, 0.0)]
    x, y, z, ln, w, h, yaw = box
    c, s = np.cos(yaw), np.sin(yaw)
    out = []
    for name, (fx, fy, fz), (sl, sw, sh) in spec:
        dx, dy, dz = fx * ln, fy * w, fz * h
        part = np.array([x + c * dx - s * dy, y + s * dx + c * dy, z + dz, sl * ln, sw * w, sh * h, yaw])
        out.append((part, name, (fz - 0.5 * sh + 0.5) * h))
    return out


def _cone(col, keep, face, side, ends, lx, ly, zb, c, ln, w, h, tint):
    _paint(col, (c > 0.45) & (c < 0.62), WHITE)
    base = c < 0.08
    _paint(col, base, (40, 40, 40))
    lateral = np.where(ends, np.abs(ly) / (0.5 * w), np.abs(lx) / (0.5 * ln))
    keep &= base | (face == FACE_TOP) | (lateral < 1.0 - 0.8 * c)
    keep &= ~((face == FACE_TOP) & ((np.abs(lx) > 0.12 * ln) | (np.abs(ly) > 0.12 * w)))


_STYLE_FUNCS = {
    "car": _car,
    "truck": _truck,
    "bus": _bus,
    "trailer": _trailer,
    "construction_vehicle": _construction,
    "barrier": _barrier,
    "pedestrian:leg": _ped_leg,
    "pedestrian:head": _ped_head,
    "bicycle:frame": _frame,
    "motorcycle:frame": _frame,
    "traffic_cone": _cone,
}
