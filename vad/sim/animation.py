"""BEV frames of an episode (matplotlib Agg) and an animated GIF of them (PIL).

One frame per replanning step (2 Hz): the tile's drivable area and dividers around the ego, every agent's
box, the ego's footprint, the raw plan (blue) and the plan it tracks (green; the filtered one when a
filter is on). World frame, north up, 60 m x 60 m around the ego.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from vad.conventions import EGO_LENGTH, EGO_REAR_AXLE_TO_CENTER, EGO_WIDTH
from vad.sim.infractions import box_polygon

HALF_VIEW = 30.0  # [m]


def _draw_poly(ax, poly, **kw) -> None:
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(np.asarray(poly.exterior.coords), closed=True, **kw))


def frame_image(scene, frame: dict, title: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB image of one frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image
    from shapely.geometry import MultiPolygon

    ex, ey, eyaw, ev = frame["ego"]
    fig, ax = plt.subplots(figsize=(5, 5))
    area = scene.tile.drivable()
    for poly in (area.geoms if isinstance(area, MultiPolygon) else [area]):
        _draw_poly(ax, poly, fc="0.88", ec="0.6", lw=0.6, zorder=0)
    for pts, _ in scene.tile.road_dividers:
        ax.plot(*np.asarray(pts).T, color="gold", lw=1.2, zorder=1)
    for pts, _ in scene.tile.lane_dividers:
        ax.plot(*np.asarray(pts).T, color="white", lw=0.8, ls="--", zorder=1)
    for i, a in enumerate(scene.agents):
        if i == 0:
            continue
        px, py, pyaw = frame["poses"][i]
        colour = "tab:red" if a.category.startswith("human.") else "0.25"
        _draw_poly(ax, box_polygon(px, py, pyaw, a.size[0], a.size[1]), fc="none", ec=colour, lw=1.0, zorder=3)
    cx, cy = ex + EGO_REAR_AXLE_TO_CENTER * np.cos(eyaw), ey + EGO_REAR_AXLE_TO_CENTER * np.sin(eyaw)
    _draw_poly(ax, box_polygon(cx, cy, eyaw, EGO_LENGTH, EGO_WIDTH), fc="tab:green", ec="darkgreen", alpha=0.6,
               zorder=4)
    for key, colour, label in (("raw", "tab:blue", "raw plan"), ("plan", "tab:green", "tracked plan")):
        p = np.vstack([[ex, ey], frame[key]])
        ax.plot(p[:, 0], p[:, 1], color=colour, marker="o", ms=3, lw=1.5, label=label, zorder=5)
    ax.set_xlim(ex - HALF_VIEW, ex + HALF_VIEW)
    ax.set_ylim(ey - HALF_VIEW, ey + HALF_VIEW)
    ax.set_aspect("equal")
    ax.set_title(f"{title}  t = {frame['t']:.1f} s  v = {ev:.1f} m/s", fontsize=8)
    ax.legend(loc="lower right", fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    buf.seek(0)
    return np.asarray(Image.open(buf).convert("RGB"))


def write_gif(path: str | os.PathLike, images: list[np.ndarray], frame_ms: int = 500) -> Path:
    """Animated GIF written under a temporary name, then renamed."""
    from PIL import Image

    if not images:
        raise ValueError(f"{path}: no frames to write")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.gif")
    frames = [Image.fromarray(im) for im in images]
    try:
        frames[0].save(tmp, save_all=True, append_images=frames[1:], duration=frame_ms, loop=0)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
