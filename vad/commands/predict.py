"""`vad predict --ckpt CKPT --data RECORDS --split val --out PREDS`: the predictions file."""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ckpt", required=True, help="checkpoint written by `vad train` (e.g. RUN_DIR/last.pt)")
    p.add_argument("--data", required=True, help="records folder")
    p.add_argument("--split", default=None, help="records split (default: predict.split, 'val')")
    p.add_argument("--out", required=True, help="predictions file (JSON lines)")
    p.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from vad.data.record import RecordFormatError
    from vad.infer.predictor import predict
    from vad.train.checkpoint import CheckpointError

    if args.config:
        print("vad predict: the config comes from the checkpoint; --config is ignored", file=sys.stderr)
    try:
        s = predict(args.ckpt, args.data, args.out, args.split, args.device, not args.no_progress, args.set)
    except (CheckpointError, RecordFormatError, ValueError, FileNotFoundError) as e:
        print(f"vad predict: {e}", file=sys.stderr)
        return 1
    per = ", ".join(f"{k} {v:.1f}" for k, v in s.mean_timings_ms.items())
    print(f"wrote {s.samples} predictions to {s.out} in {s.seconds:.1f} s; mean ms per sample: {per}")
    return 0
