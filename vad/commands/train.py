"""`vad train --config FILE [--set ...] --data RECORDS --out RUN_DIR [--resume]`.

Runs as one process or under `torchrun --nproc_per_node N -m vad.cli train ...` (DDP; gloo on CPU).
"""

from __future__ import annotations

import argparse
import os
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="records folder written by `vad data convert`")
    p.add_argument("--out", required=True, help="run folder: checkpoints, TensorBoard logs, summary.json")
    p.add_argument("--resume", action="store_true", help="continue from RUN_DIR/last.pt")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import torch

    from vad.config import resolve_config
    from vad.train.checkpoint import CheckpointError
    from vad.train.trainer import Trainer, TrainingError

    cfg = resolve_config(args.config, args.set)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1:
        # N processes on N cores: one intra-op thread each, or they fight over the cores
        torch.set_num_threads(max(1, torch.get_num_threads() // world))
    try:
        trainer = Trainer(cfg, args.data, args.out, resume=args.resume, progress=not args.no_progress,
                          device=args.device)
        summary = trainer.fit()
    except (TrainingError, CheckpointError) as e:
        print(f"vad train: {e}", file=sys.stderr)
        return 1
    if trainer.info.is_main:
        losses = ", ".join(f"{k}={v:.4g}" for k, v in summary.last_losses.items())
        print(f"trained {summary.steps} steps in {summary.seconds:.0f} s "
              f"({summary.samples_per_s:.2f} samples/s); last losses: {losses}")
        if summary.best_val:
            print("best validation: " + ", ".join(f"{k}={v:.4g}" for k, v in summary.best_val.items()))
        print(f"checkpoints in {summary.run_dir}")
    from vad.train.distributed import shutdown

    shutdown(trainer.info)
    return 0
