"""Bird's-eye view of one sample: GT and predicted map, GT and predicted agents with futures, and the plans.

Drawn in the t0 ego frame with x forward pointing up and y left pointing left (the usual BEV convention):
matplotlib's horizontal axis carries y (inverted) and the vertical axis x, both in metres.
GT map thin grey (boundary solid, divider dashed, crossing dotted), predicted map (score >= 0.5) coloured by class; GT boxes black with dotted futures,
predicted boxes (score >= 0.5) purple with their most probable mode dashed, those from 0.3 to 0.5 faint
and dashed without futures; the ego footprint at t0 filled light grey (no plan's colour);
the GT ego path, the raw plan and each filtered plan with their footprints at the last waypoint.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eval.metrics.plan_geometry import box_corners, ego_boxes
from vad.conventions import MAP_CLASS_NAMES, Box

SCORE_THRESHOLD = 0.5  # predicted agents / map elements drawn from this confidence (the paper's and the filter's)
LOW_SCORE_THRESHOLD = 0.3  # agents from here up to SCORE_THRESHOLD drawn faint and dashed, without futures
MAP_COLOURS = {"divider": "tab:orange", "ped_crossing": "tab:cyan", "boundary": "tab:red"}
GT_MAP_STYLE = {"divider": ("0.55", "--"), "ped_crossing": ("0.55", ":"), "boundary": ("0.3", "-")}  # thin, grey
PLAN_COLOURS = ("tab:green", "tab:olive", "tab:pink", "tab:brown", "tab:gray")  # filtered plans, in order
RAW_COLOUR, GT_COLOUR, PRED_COLOUR = "tab:blue", "black", "tab:purple"
EGO_COLOUR = "0.75"  # the ego footprint at t0: light grey fill, in no plan's colour (a plan starts inside it)


def _xy(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ego-frame (..., 2) points -> matplotlib (horizontal, vertical) = (y, x)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return p[:, 1], p[:, 0]


def _polygon(ax, corners: np.ndarray, **kw) -> None:
    from matplotlib.patches import Polygon

    pts = np.asarray(corners)[:, ::-1]  # (4, 2) as (y, x)
    ax.add_patch(Polygon(pts, closed=True, **kw))


def _with_origin(plan: np.ndarray) -> np.ndarray:
    return np.vstack([np.zeros((1, 2)), np.asarray(plan, dtype=np.float64)])


def draw_bev(
    ax,
    record: Any,
    pred_line: dict[str, Any] | None,
    raw_plan: np.ndarray | None,
    filtered: dict[str, np.ndarray],
    title: str = "",
    raw_label: str = "raw (learned) plan",
) -> None:
    """Draw one sample on `ax`; record: a SceneRecord; filtered: label -> (T, 2) [m] plan."""
    used: set[str] = set()

    def label(name: str) -> str:  # each legend entry once
        if name in used:
            return "_nolegend_"
        used.add(name)
        return name

    for pts, lab in zip(record.map_points, record.map_labels, strict=False):
        colour, ls = GT_MAP_STYLE[MAP_CLASS_NAMES[int(lab)]]
        ax.plot(*_xy(pts), color=colour, lw=0.8, ls=ls, label=label(f"GT {MAP_CLASS_NAMES[int(lab)]}"), zorder=1)
    if pred_line is not None:
        for m in pred_line.get("map", []):
            if m.get("score", 0.0) >= SCORE_THRESHOLD and m.get("label") in MAP_CLASS_NAMES:
                ax.plot(*_xy(m["points"]), color=MAP_COLOURS[m["label"]], lw=1.6, alpha=0.85,
                        label=label(f"pred. {m['label']}"), zorder=2)
    for i, box in enumerate(np.asarray(record.boxes, dtype=np.float64)):
        bev = box[[Box.X, Box.Y, Box.L, Box.W, Box.YAW]]
        _polygon(ax, box_corners(bev), fill=False, ec=GT_COLOUR, lw=1.0, label=label("GT agent"), zorder=4)
        fut = np.vstack([box[[Box.X, Box.Y]], record.agent_future[i][record.agent_future_mask[i]]])
        if len(fut) > 1:
            ax.plot(*_xy(fut), color=GT_COLOUR, lw=0.8, ls=":", label=label("GT agent future"), zorder=4)
    if pred_line is not None:
        for a in pred_line.get("agents", []):
            score = a.get("score", 0.0)
            if score < LOW_SCORE_THRESHOLD:
                continue
            bev = np.asarray(a["box"], dtype=np.float64)
            if score < SCORE_THRESHOLD:  # below the filter's threshold: shown, not used
                _polygon(ax, box_corners(bev), fill=False, ec=PRED_COLOUR, lw=0.8, ls="--", alpha=0.5,
                         label=label("pred. agent (0.3 <= score < 0.5)"), zorder=5)
                continue
            _polygon(ax, box_corners(bev), fill=False, ec=PRED_COLOUR, lw=1.2, label=label("pred. agent (score >= 0.5)"),
                     zorder=5)
            modes = a.get("modes", [])
            if modes:
                best = max(modes, key=lambda m: m.get("prob", 0.0))
                fut = np.vstack([bev[:2], np.asarray(best["traj"], dtype=np.float64)])
                ax.plot(*_xy(fut), color=PRED_COLOUR, lw=1.0, ls="--", label=label("pred. future (top mode)"),
                        zorder=5)
    ego0 = ego_boxes(np.zeros((1, 2)))[0]
    _polygon(ax, box_corners(ego0), fc=EGO_COLOUR, ec="0.35", alpha=0.6, label=label("ego at t0"), zorder=6)
    gt = np.asarray(record.ego_future)[np.asarray(record.ego_future_mask, bool)]
    if len(gt):
        ax.plot(*_xy(_with_origin(gt)), color=GT_COLOUR, lw=2.0, marker="x", ms=5, label=label("GT ego path"),
                zorder=7)
    plans = []
    if raw_plan is not None:
        plans.append((raw_label, np.asarray(raw_plan), RAW_COLOUR, "o"))
    for k, (name, plan) in enumerate(filtered.items()):
        plans.append((name, np.asarray(plan), PLAN_COLOURS[k % len(PLAN_COLOURS)], "s"))
    for name, plan, colour, marker in plans:
        if plan.ndim != 2 or not np.all(np.isfinite(plan)):
            continue
        ax.plot(*_xy(_with_origin(plan)), color=colour, lw=2.0, marker=marker, ms=4, label=label(name), zorder=8)
        _polygon(ax, box_corners(ego_boxes(plan)[-1]), fill=False, ec=colour, lw=1.2, ls="-", zorder=8)
    reach = [15.0] + [float(np.max(np.abs(p[:, 0]))) for _, p, _, _ in plans if p.size and np.all(np.isfinite(p))]
    top = min(60.0, max(32.0, max(reach) + 6.0))
    ax.set_xlim(16.0, -16.0)  # y left on the left
    ax.set_ylim(-12.0, top)
    ax.set_aspect("equal")
    ax.set_xlabel("y [m] (left)")
    ax.set_ylabel("x [m] (forward)")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_title(title or "BEV, t0 ego frame (x forward up, y left)", fontsize=9)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), fontsize=7, ncol=3, frameon=False)
