"""BEV plots of the worst cases of the real-scene bench: the GT scene, the real drivable area, raw and filtered.

A case is one keyframe x planner; "worst" ranks by what the raw plan did wrong (exact-box collision and
off-road steps, then the boundary crossings), then by how far the filter moved it. Drawn with
eval.plots.bev.draw_bev (x forward up, y left to the left) with the drivable area shaded underneath.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from eval.plots.bev import draw_bev
from eval.plots.save import save_png


def _num(row: dict[str, Any], key: str) -> float:
    v = row.get(key, math.nan)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return 0.0
    return v if math.isfinite(v) else 0.0


def badness(raw: dict[str, Any], filtered: list[dict[str, Any]]) -> tuple[float, float]:
    """(raw plan's collision + off-road + boundary share over 3 s, largest filter deviation [m])."""
    score = 2.0 * _num(raw, "col_box_stp3_3s") + _num(raw, "offroad_stp3_3s") + 0.5 * _num(raw, "bnd_stp3_3s")
    return score, max((_num(r, "deviation_max_m") for r in filtered), default=0.0)


def draw_area(ax, area) -> None:
    """Shade a shapely (Multi)Polygon given in the ego frame (x up, y left to the left)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    if area is None or area.is_empty:
        return
    polys = getattr(area, "geoms", [area])
    for poly in polys:
        if poly.geom_type != "Polygon":
            continue
        verts, codes = [], []
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)[:, ::-1]  # (y, x)
            verts.extend(xy.tolist())
            codes.extend([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY])
        ax.add_patch(PathPatch(MplPath(verts, codes), fc="0.92", ec="0.75", lw=0.5, zorder=0))


def plot_case(path: str | os.PathLike, result: Any, planner: str, labels: list[str], title: str) -> Path:
    """One BEV figure: keyframe `result` (eval.real.bench.KeyframeResult), the raw plan and its filtered ones."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 7.0))
    draw_area(ax, result.area)
    filtered = {lab: result.plans[lab] for lab in labels if lab in result.plans}
    draw_bev(ax, result.record, None, result.plans[planner], filtered, title=title)
    handles, names = ax.get_legend_handles_labels()
    names = [n.replace("raw (learned) plan", f"raw: {planner}") for n in names]
    ax.legend(handles, names, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return save_png(fig, path)
