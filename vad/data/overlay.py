"""Overlay of 3D boxes on the camera images (a visual check of calibration and box conventions).

The six views are tiled as a person sits in the car: front-left, front, front-right on top; back-left,
back, back-right below (names not in that layout are appended). Boxes are drawn edge by edge, an edge only
where both its corners are in front of the camera; the front face is drawn thicker.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from vad.data.projection import MIN_DEPTH, box_corners, project

LAYOUT = ("CAM_FRONT_LEFT", "CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_BACK_LEFT", "CAM_BACK", "CAM_BACK_RIGHT")
# corner index pairs (devkit corner order): front face 0-1-2-3, back face 4-5-6-7, and the four sides
EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))
FRONT = {(0, 1), (1, 2), (2, 3), (3, 0)}
PALETTE = ((255, 158, 0), (255, 99, 71), (233, 150, 70), (255, 69, 0), (255, 140, 0),
           (112, 128, 144), (255, 61, 99), (220, 20, 60), (0, 0, 230), (47, 79, 79))  # fmt: skip


def draw_boxes_overlay(
    image_paths: list[str | os.PathLike],
    camera_names: list[str],
    ego_to_img: np.ndarray,  # (N, 4, 4) ego frame -> homogeneous pixels of the stored images
    boxes: np.ndarray,  # (A, 9) vad.conventions.Box in the ego frame
    labels: np.ndarray,  # (A,) index into DETECTION_CLASSES (colour)
    out_path: str | os.PathLike,
    tile_width: int = 800,
) -> Path:
    """Write a PNG of the boxes drawn on each camera image, tiled 3 per row; returns the path."""
    from PIL import Image, ImageDraw

    order = sorted(range(len(camera_names)), key=lambda i: LAYOUT.index(camera_names[i]) if camera_names[i] in LAYOUT else 99)
    corners = box_corners(boxes)  # (A, 8, 3)
    tiles = []
    for i in order:
        img = Image.open(image_paths[i]).convert("RGB")
        draw = ImageDraw.Draw(img)
        uv, depth = project(ego_to_img[i], corners.reshape(-1, 3))
        uv, depth = uv.reshape(-1, 8, 2), depth.reshape(-1, 8)
        width = max(1, img.width // 400)
        for a in range(len(corners)):
            colour = PALETTE[int(labels[a]) % len(PALETTE)]
            for e in EDGES:
                if depth[a, e[0]] > MIN_DEPTH and depth[a, e[1]] > MIN_DEPTH:
                    draw.line([tuple(uv[a, e[0]]), tuple(uv[a, e[1]])], fill=colour, width=width * (2 if e in FRONT else 1))
        draw.text((8, 8), camera_names[i], fill=(255, 255, 255))
        scale = tile_width / img.width
        tiles.append(img.resize((tile_width, round(img.height * scale))))
    rows = (len(tiles) + 2) // 3
    th = max(t.height for t in tiles)
    sheet = Image.new("RGB", (tile_width * min(3, len(tiles)), th * rows))
    for j, t in enumerate(tiles):
        sheet.paste(t, ((j % 3) * tile_width, (j // 3) * th))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.tmp")
    sheet.save(tmp, format="PNG")
    os.replace(tmp, out_path)
    return out_path


def draw_record_overlay(store, record, out_path: str | os.PathLike, tile_width: int = 800) -> Path:
    """The overlay of one `SceneRecord` of a `RecordStore`: its GT boxes through its own calibration."""
    from vad.data.projection import ego_to_image

    if not record.camera_names:
        raise ValueError(f"record {record.sample_token} has no cameras to draw on")
    paths = [store.image_path(record, c) for c in range(len(record.camera_names))]
    e2i = ego_to_image(record.intrinsics, record.cam_to_ego)
    return draw_boxes_overlay(paths, record.camera_names, e2i, record.boxes, record.labels, out_path, tile_width)
