"""Front camera of one sample with the plans drawn on the ground (z = 0) through the record's calibration.

Each plan is drawn as a translucent band of the ego's width along its path (densified between waypoints,
starting at the t0 rear axle) with its centre line; the GT ego path dashed. Points closer than
`NEAR_DEPTH` to the image plane are dropped. `front_camera_image` returns None (the caller skips the panel)
when a record has no CAM_FRONT or its image cannot be read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vad.conventions import EGO_WIDTH
from vad.data.projection import ego_to_image, project

NEAR_DEPTH = 1.0  # [m] band points nearer the camera than this are not drawn
SUBSTEPS = 8  # points per waypoint interval


def front_camera_image(store: Any, record: Any) -> tuple[np.ndarray, np.ndarray, Path] | None:
    """(image (H, W, 3) uint8, ego_to_img (4, 4), path) of CAM_FRONT, or None when there is none."""
    if "CAM_FRONT" not in record.camera_names:
        return None
    cam = record.camera_names.index("CAM_FRONT")
    try:
        from PIL import Image

        path = store.image_path(record, cam)
        with Image.open(path) as im:
            image = np.asarray(im.convert("RGB"))
    except (OSError, ValueError, Image.DecompressionBombError):
        return None
    scale = np.diag([image.shape[1] / record.image_sizes[cam][0], image.shape[0] / record.image_sizes[cam][1], 1.0])
    return image, ego_to_image(scale @ record.intrinsics[cam], record.cam_to_ego[cam]), path


def ground_band(plan: np.ndarray, width: float = EGO_WIDTH) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, left, right) (P, 2) [m]: the path from the origin through the plan, densified, and its edges."""
    path = np.vstack([np.zeros((1, 2)), np.asarray(plan, dtype=np.float64)])
    s = np.linspace(0.0, len(path) - 1, (len(path) - 1) * SUBSTEPS + 1)
    centre = np.column_stack([np.interp(s, np.arange(len(path)), path[:, k]) for k in (0, 1)])
    tangent = np.gradient(centre, axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    tangent = np.where(norm > 1e-6, tangent / np.maximum(norm, 1e-12), [1.0, 0.0])
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    return centre, centre + normal * width / 2, centre - normal * width / 2


def _ground(points: np.ndarray) -> np.ndarray:
    return np.column_stack([points, np.zeros(len(points))])


def draw_camera(ax, image: np.ndarray, ego_to_img: np.ndarray, plans: list[tuple[str, np.ndarray, str]],
                gt_path: np.ndarray | None, title: str = "CAM_FRONT") -> None:
    """Draw `image` and every (name, plan (T, 2) [m], colour) on the ground; gt_path (T', 2) dashed."""
    from matplotlib.patches import Polygon

    h, w = image.shape[:2]
    ax.imshow(image)
    for name, plan, colour in plans:
        plan = np.asarray(plan, dtype=np.float64)
        if plan.ndim != 2 or len(plan) == 0 or not np.all(np.isfinite(plan)):
            continue
        centre, left, right = ground_band(plan)
        (uc, dc), (ul, dl), (ur, dr) = (project(ego_to_img, _ground(p)) for p in (centre, left, right))
        ok = (dc > NEAR_DEPTH) & (dl > NEAR_DEPTH) & (dr > NEAR_DEPTH)
        if ok.sum() < 2:
            continue
        band = np.vstack([ul[ok], ur[ok][::-1]])
        ax.add_patch(Polygon(band, closed=True, fc=colour, ec="none", alpha=0.3))
        ax.plot(uc[ok, 0], uc[ok, 1], color=colour, lw=2.0, label=name)
    if gt_path is not None and len(gt_path):
        centre = ground_band(gt_path)[0]
        uv, d = project(ego_to_img, _ground(centre))
        ok = d > NEAR_DEPTH
        if ok.sum() >= 2:
            ax.plot(uv[ok, 0], uv[ok, 1], color="black", lw=1.5, ls="--", label="GT ego path")
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize=7)
