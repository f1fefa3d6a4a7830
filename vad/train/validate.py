"""Periodic validation during training: planning L2 and collision rate on the validation split.

Uses the evaluation's own metrics (eval.metrics.planning) on the plan for each sample's command; returns
{} when the records have no validation split.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from vad.config import Config


@torch.no_grad()
def validate(model: nn.Module, cfg: Config, records_dir: str | Path, device: torch.device,
             max_samples: int | None = None) -> dict[str, float]:
    from eval.metrics.planning import PlanningGT, aggregate, planning_metrics
    from vad.data.dataset import RecordDataset, build_dataloader

    dataset = RecordDataset(records_dir, cfg.train.val_split, cfg.data, train=False)
    if len(dataset) == 0:
        return {}
    if cfg.train.subset > 0 and cfg.train.val_split == cfg.train.split:  # an overfit check: the same samples
        dataset.tokens = dataset.tokens[: cfg.train.subset]
    limit = min(len(dataset), max_samples or cfg.train.val_max_samples)
    if limit < len(dataset):  # an even spread over the split, always the same samples
        idx = np.linspace(0, len(dataset) - 1, limit).round().astype(int)
        dataset.tokens = [dataset.tokens[i] for i in idx]
    loader = build_dataloader(dataset, cfg.data, batch_size=cfg.train.batch_size, shuffle=False)
    was_training = model.training
    model.eval()
    rows = []
    for sample in loader:
        pred = model(sample.inputs.to(device))
        plans = pred.plan.float().cpu().numpy()
        for b, token in enumerate(sample.tokens):
            gt = PlanningGT.from_record(dataset.store.load(token))
            rows.append(planning_metrics(plans[b], gt, cfg.eval))
    model.train(was_training)
    agg = aggregate(rows)
    return {
        "l2_1s": agg.get("l2_stp3_1s", float("nan")),
        "l2_2s": agg.get("l2_stp3_2s", float("nan")),
        "l2_3s": agg.get("l2_stp3_3s", float("nan")),
        "col_3s": agg.get("col_box_stp3_3s", float("nan")),
        "samples": float(len(rows)),
    }
