"""The report's sample figures and their captions (eval.plots.bev, eval.report.figures / selection): what is drawn
is told apart, and per-sample numbers carry the table's units."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from matplotlib.colors import to_rgb

from eval.plots.bev import draw_bev
from eval.report.figures import _score_text
from eval.report.selection import select_samples


def _record() -> SimpleNamespace:
    """The fields draw_bev reads: no map, no agents, a straight GT ego future."""
    gt = np.column_stack([4.0 * np.arange(1, 7), np.zeros(6)])
    return SimpleNamespace(map_points=np.zeros((0, 20, 2)), map_labels=np.zeros(0, int), boxes=np.zeros((0, 9)),
                           agent_future=np.zeros((0, 6, 2)), agent_future_mask=np.zeros((0, 6), bool),
                           ego_future=gt, ego_future_mask=np.ones(6, bool))


def test_the_ego_at_t0_is_in_no_plan_colour():
    """Every plan starts at the rear axle, inside the ego box: a plan in the ego's colour vanishes in it (a
    filter's emergency stop ends there)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    raw = np.column_stack([4.0 * np.arange(1, 7), np.linspace(0.0, 2.0, 6)])
    stop = np.column_stack([np.linspace(0.5, 1.0, 6), np.zeros(6)])
    filtered = {f"filter {k}": stop + [0.0, 0.1 * k] for k in range(5)}
    fig, ax = plt.subplots()
    draw_bev(ax, _record(), None, raw, filtered)
    ego = [p for p in ax.patches if p.get_label() == "ego at t0"]
    assert len(ego) == 1
    plan_colours = {to_rgb(line.get_color()) for line in ax.lines if line.get_label() in {"raw (learned) plan", *filtered}}
    assert len(plan_colours) == 6
    assert to_rgb(ego[0].get_facecolor()[:3]) not in plan_colours
    plt.close(fig)


def test_per_sample_collision_reads_in_percent_like_the_table():
    """The tables show collision rates in percent; a caption's bare "collision 0.33" (a fraction) read as 0.33 %."""
    row = {"source": "learned", "l2_stp3_3s": 1.5, "col_box_stp3_3s": 1.0 / 3.0, "status": ""}
    text = _score_text(row)
    assert "collision 33.33 %" in text and "L2 3 s 1.50 m" in text
    (_, why), = select_samples([{**row, "token": "t"}], "learned", None, 1)
    assert "collision 33.33 %" in why
