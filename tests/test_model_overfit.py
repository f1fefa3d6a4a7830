"""A few dozen nano steps on one fixed batch: the total loss and each main group of terms go down."""

from dataclasses import replace
from pathlib import Path

import pytest
import torch
from vad_model_cases import one_thread, toy_targets

from vad.config import resolve_config
from vad.losses.criterion import build_criterion
from vad.model import build_model
from vad.model.example_inputs import example_inputs

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.slow
def test_nano_loss_goes_down_on_a_fixed_batch():
    cfg = resolve_config([CONFIGS / "nano.toml"], ["model.dropout=0.0", "data.image_size=[160, 96]"])
    with one_thread():
        _run(cfg)


def _run(cfg):
    torch.manual_seed(0)
    model = build_model(cfg).train()
    crit = build_criterion(cfg)
    inputs = example_inputs(1, cfg.data.queue_length + 1, cfg.data.image_size, cameras=3, seed=1)
    # moving at 1 m/s: nano's plan prior (the ego-status velocity held) then misses the toy plan to start with
    inputs = replace(inputs, ego_status=inputs.ego_status + 1.0)
    targets = toy_targets(1, seed=2)
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3)
    history = []
    for _ in range(25):
        out = crit(model(inputs), targets)
        opt.zero_grad()
        out["total"].backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 35.0)
        opt.step()
        history.append({k: v.item() for k, v in out.items()})
    first, last = history[0], history[-1]
    assert last["total"] < 0.5 * first["total"], (first, last)
    for group in ("agent_box", "map_pts", "motion_reg", "plan_l1"):
        assert last[group] < 0.7 * first[group], group
