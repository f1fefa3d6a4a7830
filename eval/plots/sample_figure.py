"""One PNG per chosen sample: the BEV panel, and the front camera panel where the record has an image."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from eval.plots.bev import PLAN_COLOURS, RAW_COLOUR, draw_bev
from eval.plots.camera import draw_camera, front_camera_image
from eval.plots.save import save_png


def plot_sample(
    path: str | os.PathLike,
    store: Any,
    record: Any,
    pred_line: dict[str, Any] | None,
    raw_plan: np.ndarray | None,
    filtered: dict[str, np.ndarray],
    caption: str = "",
    raw_label: str = "raw (learned) plan",
) -> Path:
    """Write the figure of one sample; `filtered` maps a source label to its (T, 2) [m] plan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cam = front_camera_image(store, record)
    if cam is None:
        fig, ax_bev = plt.subplots(figsize=(7.5, 9.5), layout="constrained")
        ax_cam = None
    else:
        aspect = cam[0].shape[1] / cam[0].shape[0]
        fig, (ax_bev, ax_cam) = plt.subplots(1, 2, figsize=(7.0 + 5.0 * aspect, 9.5), layout="constrained",
                                             gridspec_kw={"width_ratios": [1.0, 0.9 * aspect]})
    title = "BEV, t0 ego frame: x forward (up), y left; metres"
    draw_bev(ax_bev, record, pred_line, raw_plan, filtered, title, raw_label)
    if ax_cam is not None:
        plans = ([(raw_label, raw_plan, RAW_COLOUR)] if raw_plan is not None else []) + [
            (name, plan, PLAN_COLOURS[k % len(PLAN_COLOURS)]) for k, (name, plan) in enumerate(filtered.items())
        ]
        gt = np.asarray(record.ego_future)[np.asarray(record.ego_future_mask, bool)]
        draw_camera(ax_cam, cam[0], cam[1], plans, gt, "CAM_FRONT, plans on the ground (z = 0)")
    fig.suptitle(f"{record.scene_name}  {record.sample_token}\n{caption}", fontsize=9)
    return save_png(fig, path)
