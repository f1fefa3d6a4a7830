"""Run a checkpoint over a records split and write the predictions file (docs/predictions_format.md).

Deterministic: eval mode, no augmentation, the manifest's order, fixed seed.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import torch

from vad.infer.export import prediction_lines
from vad.model.module_timer import ModuleTimer

TIMED_MODULES = {"backbone": "backbone", "bev_encoder": "bev_encoder", "agent_head": "agent",
                 "map_head": "map", "motion_head": "motion", "planning_head": "planning"}


@dataclass
class PredictSummary:
    samples: int
    seconds: float
    out: str
    mean_timings_ms: dict[str, float]


def load_model(ckpt_path: str | Path, device: torch.device | str = "cpu", sets: list[str] | None = None):
    """(model in eval mode, its Config, the checkpoint's step) from a checkpoint file.

    The architecture comes from the checkpoint's saved config; `sets` may override only the sections that do
    not change the network (predict, filter, eval).
    """
    from vad.config.loader import config_from_dict, config_to_dict, resolve_config
    from vad.model import build_model
    from vad.train.checkpoint import load_checkpoint
    from vad.train.trainer import config_from_checkpoint

    ckpt = load_checkpoint(ckpt_path)
    cfg = config_from_checkpoint(ckpt, str(ckpt_path))
    if sets:
        bad = [s for s in sets if s.split(".", 1)[0] not in ("predict", "filter", "eval")]
        if bad:
            raise ValueError(f"--set {bad[0]}: only predict.*, filter.* and eval.* may change at inference")
        over = config_to_dict(resolve_config([], sets))  # checks each key and value
        merged = config_to_dict(cfg)
        for s in sets:  # the keys named, on top of the checkpoint's values (these sections are flat)
            section, key = s.split("=", 1)[0].strip().split(".", 1)
            merged[section][key] = over[section][key]
        cfg = config_from_dict(merged, "--set " + " --set ".join(sets))
    # every weight comes from the checkpoint: the file the backbone started from is not read (it may be on
    # another machine, or moved since)
    model = build_model(replace(cfg, model=replace(cfg.model, backbone_weights="")))
    model.load_state_dict(ckpt["model"])
    model.to(device).eval()
    return model, cfg, int(ckpt["step"])


def predict(ckpt_path: str | Path, records_dir: str | Path, out_path: str | Path, split: str | None = None,
            device: str = "cpu", progress: bool = True, cfg_sets: list[str] | None = None) -> PredictSummary:
    from tqdm import tqdm

    from vad.data.dataset import RecordDataset, build_dataloader
    from vad.output_paths import input_problem

    out_path = Path(out_path)
    if out_path.is_dir():  # before any work: otherwise found only at the final rename
        raise ValueError(f"{out_path}: is a folder; give the path of the predictions file to write")
    problem = input_problem("--out", out_path, {"--ckpt": ckpt_path})  # the trained weights, replaced by lines
    if problem:
        raise ValueError(problem)
    torch.manual_seed(0)
    model, cfg, step = load_model(ckpt_path, device, cfg_sets)
    split = split or cfg.predict.split
    dataset = RecordDataset(records_dir, split, cfg.data, train=False)
    if len(dataset) == 0:
        raise ValueError(f"{records_dir}: split '{split}' has no samples")
    loader = build_dataloader(dataset, cfg.data, batch_size=cfg.predict.batch_size, shuffle=False)
    timer = ModuleTimer(model, tuple(TIMED_MODULES))
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.tmp-{os.getpid()}")
    sums: dict[str, float] = {}
    started = time.perf_counter()
    n = 0
    try:  # nothing half-written stays behind: an error, Ctrl-C or SIGTERM (as KeyboardInterrupt) removes tmp
        with open(tmp, "w") as f, torch.inference_mode():
            for sample in tqdm(loader, desc="predict", disable=not progress, dynamic_ncols=True):
                sample = sample.to(device)
                t0 = time.perf_counter()
                pred = model(sample.inputs)
                total_ms = (time.perf_counter() - t0) * 1e3
                per_module = timer.reset()
                scenes = [dataset.store.load(t).scene_token for t in sample.tokens]
                lines = prediction_lines(pred, sample.inputs, sample.tokens, scenes, cfg.predict.max_agents,
                                         cfg.predict.max_map)
                bsz = len(lines)
                timings = {TIMED_MODULES[k]: round(v / bsz, 3) for k, v in per_module.items()}
                timings["total"] = round(total_ms / bsz, 3)
                for line in lines:
                    line["timings_ms"] = timings
                    line["source"] = {"ckpt": str(ckpt_path), "config": cfg.name, "step": step}
                    f.write(json.dumps(line) + "\n")
                for k, v in timings.items():
                    sums[k] = sums.get(k, 0.0) + v * bsz
                n += bsz
        os.replace(tmp, out_path)
    finally:
        timer.close()
        tmp.unlink(missing_ok=True)
    return PredictSummary(samples=n, seconds=time.perf_counter() - started, out=str(out_path),
                          mean_timings_ms={k: v / max(n, 1) for k, v in sums.items()})
