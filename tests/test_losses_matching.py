"""Matched losses: agent and map matching invariances, polyline orderings, winner-takes-all motion, and
the Criterion's named terms and non-finite stop."""

from dataclasses import replace
from pathlib import Path

import pytest
import torch
from vad_model_cases import crossing, one_thread, toy_targets

from vad.config import resolve_config
from vad.conventions import MAP_POINTS, MapClass
from vad.losses.config import LossConfig
from vad.losses.criterion import NonFiniteLossError, build_criterion
from vad.losses.map_loss import map_losses, match_map
from vad.losses.motion_loss import motion_losses
from vad.losses.polyline_orderings import equivalent_orderings
from vad.model import build_model
from vad.model.example_inputs import example_inputs


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
CFG = LossConfig()


@pytest.fixture(scope="module")
def nano_prediction():
    cfg = resolve_config([CONFIGS / "nano.toml"])
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    with torch.no_grad():
        return model(example_inputs(2, 1, cfg.data.image_size)), cfg


def permute_targets(t, perm_agents, perm_map):
    return replace(
        t,
        boxes=t.boxes[:, perm_agents], labels=t.labels[:, perm_agents], agent_mask=t.agent_mask[:, perm_agents],
        agent_future=t.agent_future[:, perm_agents], agent_future_mask=t.agent_future_mask[:, perm_agents],
        map_points=t.map_points[:, perm_map], map_labels=t.map_labels[:, perm_map], map_mask=t.map_mask[:, perm_map],
    )  # fmt: skip


def test_criterion_invariant_to_permuting_ground_truth(nano_prediction):
    pred, cfg = nano_prediction
    crit = build_criterion(cfg)
    t = toy_targets(2)
    base = crit(pred, t)
    g = torch.Generator().manual_seed(5)
    shuffled = crit(pred, permute_targets(t, torch.randperm(t.boxes.shape[1], generator=g), torch.randperm(t.map_points.shape[1], generator=g)))
    assert base.keys() == shuffled.keys()
    for k in base:
        assert shuffled[k].item() == pytest.approx(base[k].item(), rel=1e-5, abs=1e-6), k


def test_criterion_names_weights_and_total(nano_prediction):
    pred, cfg = nano_prediction
    crit = build_criterion(cfg)
    out = crit(pred, toy_targets(2))
    names = {"agent_cls", "agent_box", "map_cls", "map_pts", "map_dir", "motion_reg", "motion_cls",
             "plan_l1", "plan_col", "plan_bound", "plan_dir", "total"}  # fmt: skip
    assert names <= out.keys()
    assert {f"agent_cls.d{i}" for i in range(cfg.model.decoder_layers - 1)} <= out.keys()
    assert out["total"].item() == pytest.approx(sum(v.item() for k, v in out.items() if k != "total"), rel=1e-5)
    # the weight is applied in one place: doubling it doubles the term
    double = build_criterion(replace(cfg, loss=replace(cfg.loss, plan_l1=2.0)))(pred, toy_targets(2))
    assert double["plan_l1"].item() == pytest.approx(2 * out["plan_l1"].item(), rel=1e-6)
    no_deep = build_criterion(replace(cfg, loss=replace(cfg.loss, deep_supervision=False)))(pred, toy_targets(2))
    assert not any("." in k for k in no_deep)


def test_criterion_with_no_ground_truth_is_finite(nano_prediction):
    pred, cfg = nano_prediction
    t = toy_targets(2)
    empty = replace(t, agent_mask=torch.zeros_like(t.agent_mask), map_mask=torch.zeros_like(t.map_mask),
                    ego_future_mask=torch.zeros_like(t.ego_future_mask))  # fmt: skip
    out = build_criterion(cfg)(pred, empty)
    assert torch.isfinite(out["total"]) and out["agent_box"].item() == 0.0 and out["plan_l1"].item() == 0.0


def test_criterion_stops_on_non_finite_naming_the_term(nano_prediction):
    pred, cfg = nano_prediction
    t = toy_targets(2)
    bad = replace(t, ego_future=t.ego_future.clone())
    bad.ego_future[0, 0, 0] = float("nan")
    with pytest.raises(NonFiniteLossError, match="plan_l1"):
        build_criterion(cfg)(pred, bad)


def test_orderings_counts():
    div = torch.stack([torch.linspace(0, 10, MAP_POINTS), torch.zeros(MAP_POINTS)], -1)
    ring = crossing(0.0, 0.0, 2.0, 5.0)
    pts = torch.stack([div, ring, ring, div])
    labels = torch.tensor([MapClass.DIVIDER, MapClass.PED_CROSSING, MapClass.BOUNDARY, MapClass.BOUNDARY])
    orderings, valid = equivalent_orderings(pts, labels)
    assert valid.sum(-1).tolist() == [2, 2 * (MAP_POINTS - 1), 2 * (MAP_POINTS - 1), 2]
    assert torch.equal(orderings[0, 1], div.flip(0))
    # every valid ordering of a closed ring is closed and holds the same point set
    for o in orderings[1][valid[1]]:
        assert torch.allclose(o[0], o[-1])
        assert torch.allclose(torch.sort(o[:-1].sum(-1)).values, torch.sort(ring[:-1].sum(-1)).values)


def _map_loss(logits, points, gt_points, labels):
    mask = torch.ones(labels.shape, dtype=torch.bool)
    m = match_map(logits, points, gt_points, labels, mask, CFG)
    return {k: v.item() for k, v in map_losses(logits, points, labels, m, CFG).items()}


def test_map_loss_invariant_to_divider_reversal_and_crossing_shift():
    torch.manual_seed(0)
    div = torch.stack([torch.linspace(-10, 10, MAP_POINTS), torch.full((MAP_POINTS,), 2.0)], -1)
    ring = crossing(8.0, 0.0, 2.0, 6.0)
    gt = torch.stack([div, ring])[None]
    labels = torch.tensor([[MapClass.DIVIDER, MapClass.PED_CROSSING]])
    pred_pts = gt + 0.3 * torch.randn_like(gt)
    pred_pts = torch.cat([pred_pts, torch.randn(1, 3, MAP_POINTS, 2) * 10], 1)  # extra unmatched queries
    logits = torch.randn(1, 5, 3)
    base = _map_loss(logits, pred_pts, gt, labels)
    shifted_ring = torch.cat([ring[7:-1], ring[:7], ring[7:8]])  # start at point 7, re-closed
    for variant in (torch.stack([div.flip(0), ring]), torch.stack([div, shifted_ring]), torch.stack([div, shifted_ring.flip(0)])):
        out = _map_loss(logits, pred_pts, variant[None], labels)
        for k in base:
            assert out[k] == pytest.approx(base[k], rel=1e-5, abs=1e-7), k
    # and not invariant to a real change of the geometry
    moved = torch.stack([div + torch.tensor([0.0, 3.0]), ring])[None]
    assert _map_loss(logits, pred_pts, moved, labels)["pts"] > base["pts"] + 0.1


def test_motion_winner_takes_all_by_final_displacement():
    b, q, k, t = 1, 2, 3, 6
    gt_boxes = torch.zeros(1, 1, 9)
    gt_boxes[0, 0, :2] = torch.tensor([5.0, 1.0])
    steps = torch.arange(1, t + 1, dtype=torch.float32)
    rel = torch.stack([2.0 * steps, 0.1 * steps], -1)  # (T, 2)
    gt_future = (gt_boxes[0, 0, :2] + rel)[None, None]
    offsets = torch.zeros(b, q, k, t, 2)
    offsets[0, 1, 0] = rel * 0.5  # close early, far at the end
    offsets[0, 1, 2] = rel  # exact
    offsets[0, 1, 1] = rel + torch.tensor([0.0, 3.0])
    logits = torch.zeros(b, q, k)
    matches = [(torch.tensor([1]), torch.tensor([0]))]
    mask = torch.ones(1, 1, t, dtype=torch.bool)
    out = motion_losses(offsets, logits, gt_boxes, gt_future, mask, matches, CFG)
    assert out["reg"].item() == pytest.approx(0.0, abs=1e-6)
    better = logits.clone()
    better[0, 1, 2] = 4.0
    assert motion_losses(offsets, better, gt_boxes, gt_future, mask, matches, CFG)["cls"] < out["cls"]
    # the last *valid* step decides: with the last two steps masked, mode 0 scaled by 0.5 stays worse
    mask[..., -2:] = False
    assert motion_losses(offsets, logits, gt_boxes, gt_future, mask, matches, CFG)["reg"].item() == pytest.approx(0.0, abs=1e-6)
