"""Heatmap query proposals (model.agent_query_init = "heatmap") and their dense loss."""

import pytest
import torch
from torch import nn
from vad_model_cases import nano_loss_terms

from vad.conventions import BOX_DIM, X_RANGE, Y_RANGE, Box
from vad.losses.heatmap_loss import heatmap_loss, heatmap_targets
from vad.model.bev_heatmap import HeatmapProposals
from vad.model.config import ModelConfig

H, W, C = 32, 16, 10
CELL_X, CELL_Y = (X_RANGE[1] - X_RANGE[0]) / H, (Y_RANGE[1] - Y_RANGE[0]) / W


def _boxes(xy_labels):
    boxes = torch.zeros(1, len(xy_labels), BOX_DIM)
    for i, (x, y, _) in enumerate(xy_labels):
        boxes[0, i, Box.X], boxes[0, i, Box.Y] = x, y
    labels = torch.tensor([[lab for *_, lab in xy_labels]])
    return boxes, labels


def test_targets_peak_at_the_centre_cell_of_the_class_and_skip_masked_or_out_of_range():
    boxes, labels = _boxes([(10.2, -3.1, 0), (-5.0, 4.0, 8), (40.0, 0.0, 0), (0.0, 0.0, 3)])
    mask = torch.tensor([[True, True, True, False]])
    t = heatmap_targets(boxes, labels, mask, (C, H, W), sigma=1.0)
    row, col = int((10.2 - X_RANGE[0]) // CELL_X), int((-3.1 - Y_RANGE[0]) // CELL_Y)
    assert t[0, 0, row, col] == 1.0
    assert t[0, 0, row + 1, col] == pytest.approx(torch.exp(torch.tensor(-0.5)).item())
    row8, col8 = int((-5.0 - X_RANGE[0]) // CELL_X), int((4.0 - Y_RANGE[0]) // CELL_Y)
    assert t[0, 8, row8, col8] == 1.0 and t[0, 0, row8, col8] < 1e-6  # its own class channel only
    assert (t == 1.0).sum() == 2  # the agent 40 m ahead is outside the grid, the masked one is left out
    assert t[0, 3].max() == 0.0


def test_loss_is_small_for_a_heatmap_that_matches_its_targets():
    boxes, labels = _boxes([(10.2, -3.1, 0), (-5.0, 4.0, 8)])
    mask = torch.ones(1, 2, dtype=torch.bool)
    target = heatmap_targets(boxes, labels, mask, (C, H, W), 1.0)
    good = torch.where(target >= 1.0, torch.tensor(9.0), torch.tensor(-9.0))
    flat = torch.full((1, C, H, W), -4.6)  # the untrained prior (0.01 everywhere)
    assert heatmap_loss(good, boxes, labels, mask, 1.0) < 0.05 * heatmap_loss(flat, boxes, labels, mask, 1.0)


class _Fixed(nn.Module):
    def __init__(self, logits):
        super().__init__()
        self.logits = logits

    def forward(self, x):
        return self.logits.expand(x.shape[0], -1, -1, -1)


def test_proposals_sit_at_the_heatmap_peaks_with_their_class():
    torch.manual_seed(0)
    prop = HeatmapProposals(dims=16, num_classes=C, num_queries=5, bev_shape=(H, W))
    logits = torch.full((1, C, H, W), -5.0)
    logits[0, 2, 20, 3] = 4.0
    logits[0, 2, 21, 3] = 3.0  # a shoulder of the same peak: suppressed by the local-maximum rule
    logits[0, 7, 5, 12] = 2.0
    prop.head = _Fixed(logits)
    bev = torch.randn(2, H * W, 16)
    out = prop(bev)
    assert out.reference.shape == (2, 5, 2) and out.content.shape == (2, 5, 16)
    expect = torch.tensor([[(20 + 0.5) / H, (3 + 0.5) / W], [(5 + 0.5) / H, (12 + 0.5) / W]])
    assert torch.allclose(out.reference[0, :2], expect)
    feat = bev[1, 20 * W + 3] + prop.class_embed.weight[2]
    assert torch.allclose(out.content[1, 0], feat)  # that cell's feature plus its class embedding


def test_config_checks_the_query_init_and_only_the_heatmap_model_has_the_term():
    with pytest.raises(ValueError, match="agent_query_init"):
        ModelConfig(agent_query_init="anchors")
    for init, has in (("heatmap", True), ("learned", False)):
        terms = nano_loss_terms([f"model.agent_query_init={init}"])
        assert ("agent_heatmap" in terms) is has
        assert torch.isfinite(terms["total"])
