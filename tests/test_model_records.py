"""The network and the criterion on a real collated batch (records converted from the tiny dataset):
the data -> model -> loss contracts fit together, with a missing previous frame in the batch."""

from pathlib import Path

import data_tiny_nuscenes as tiny
import pytest
import torch
from vad_model_cases import one_thread

from vad.config import resolve_config
from vad.data.convert import convert_dataset
from vad.data.dataset import RecordDataset, build_dataloader
from vad.losses.criterion import build_criterion
from vad.model import build_model

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    root = tiny.write_tiny_dataset(tmp_path_factory.mktemp("tiny_model"))
    out = tmp_path_factory.mktemp("rec_model") / "records"
    convert_dataset(root, tiny.VERSION, out, progress=False)
    cfg = resolve_config([CONFIGS / "nano.toml"], ["data.image_size=[96, 64]", "data.max_agents=5", "data.max_map=6",
                                                   "data.queue_length=1"])  # a previous frame in the batch
    ds = RecordDataset(out, "train", cfg.data, train=False)
    return cfg, next(iter(build_dataloader(ds, cfg.data, batch_size=2, shuffle=False)))


def test_model_and_criterion_on_collated_records(batch):
    cfg, sample = batch
    assert not bool(sample.inputs.frame_valid.all())  # the first sample starts its scene
    with one_thread():
        torch.manual_seed(0)
        model = build_model(cfg).train()
        pred = model(sample.inputs)
        losses = build_criterion(cfg)(pred, sample.targets)
        losses["total"].backward()
    assert pred.plan.shape == sample.targets.ego_future.shape
    assert torch.isfinite(losses["total"]) and losses["agent_box"] > 0 and losses["map_pts"] > 0
    assert model.planning_head.plan_branch[-1].weight.grad.abs().sum() > 0
