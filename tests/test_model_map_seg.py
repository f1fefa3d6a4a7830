"""Auxiliary BEV map segmentation (model.map_seg_aux): rasterised targets and the loss term."""

import torch
from vad_model_cases import nano_loss_terms

from vad.conventions import MapClass
from vad.losses.map_seg_loss import map_seg_loss, map_seg_targets
from vad.model.bev_grid import cell_centers

H, W = 32, 16


def test_targets_mark_the_cells_a_polyline_passes_within_the_radius():
    xs = torch.linspace(-28.0, 28.0, 20)
    line = torch.stack([xs, torch.full_like(xs, 2.0)], -1)  # a divider 2 m to the left
    other = torch.stack([xs, torch.full_like(xs, -6.0)], -1)
    points = torch.stack([line, other])[None]  # (1, 2, 20, 2)
    labels = torch.tensor([[int(MapClass.DIVIDER), int(MapClass.BOUNDARY)]])
    mask = torch.tensor([[True, False]])
    t = map_seg_targets(points, labels, mask, (3, H, W), radius=1.0)
    ctr = cell_centers(H, W)
    rows = (ctr[..., 0] >= -28.0) & (ctr[..., 0] <= 28.0)
    expect = ((ctr[..., 1] - 2.0).abs() <= 1.0) & rows
    assert torch.equal(t[0, MapClass.DIVIDER].bool(), expect)
    assert t[0, MapClass.BOUNDARY].sum() == 0  # masked out
    assert t[0, MapClass.PED_CROSSING].sum() == 0
    good = torch.where(t > 0, torch.tensor(8.0), torch.tensor(-8.0))
    flat = torch.full_like(good, -4.6)
    assert map_seg_loss(good, points, labels, mask, 1.0, 0.25, 2.0) < 0.01 * map_seg_loss(flat, points, labels, mask, 1.0, 0.25, 2.0)


def test_the_term_exists_only_with_the_head():
    for on in (True, False):
        terms = nano_loss_terms([f"model.map_seg_aux={'true' if on else 'false'}"])
        assert ("map_seg" in terms) is on
        assert torch.isfinite(terms["total"])
