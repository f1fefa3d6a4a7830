"""`vad bench train`: training throughput (samples/s) of a preset, 1 process vs N processes (torchrun).

Uses `--data RECORDS` or makes a small synthetic world in a temporary folder. Each run trains `--steps`
optimizer steps; the rate is taken over the steps after the first two (start-up and first-step costs out).
On a GPU it reports bf16 samples/s and peak allocated memory; on the CPU the peak resident memory of the
(first) training process. The runs are side by side in one invocation, so the ratio is meaningful even on a
noisy machine; the absolute numbers are not.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from vad.commands.arg_types import positive_int

REPO = Path(__file__).resolve().parents[2]
MIN_STEPS = 4  # the rate is taken over the steps after the first two, between step 2 and the last


def steps_type(text: str) -> int:
    """--steps: an integer >= MIN_STEPS."""
    value = positive_int(text)
    if value < MIN_STEPS:
        raise argparse.ArgumentTypeError(f"{value} must be >= {MIN_STEPS} (the first two steps are not timed)")
    return value


def procs_type(text: str) -> list[int]:
    """--procs: comma-separated process counts, each >= 1."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"{text!r}: give comma-separated process counts, e.g. 1,2")
    return [positive_int(t) for t in items]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", default=None, help="records folder (default: a 2-scene synthetic world)")
    p.add_argument("--steps", type=steps_type, default=12,
                   help=f"optimizer steps per run, at least {MIN_STEPS} (the first two are not timed; default 12)")
    p.add_argument("--procs", type=procs_type, default=[1, 2],
                   help="comma-separated process counts, each >= 1 (torchrun for > 1; default 1,2)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")


def _rate(run: Path, batch: int, world: int) -> float:
    times = [json.loads(ln)["time"] for ln in (run / "losses.jsonl").read_text().splitlines()]
    if len(times) < MIN_STEPS:
        raise RuntimeError(f"{run}: too few steps to time (need >= {MIN_STEPS})")
    return (len(times) - 2) * batch * world / (times[-1] - times[1])


def _make_records(tmp: Path, cfg_args: list[str]) -> Path:
    from vad.cli import main

    world, records = tmp / "world", tmp / "records"
    if main(["data", "synth", "--out", str(world), "--scenes", "2", "--quiet",
             "--set", "synth.scene_seconds=8", *cfg_args]) != 0:
        raise RuntimeError("could not generate the synthetic world")
    if main(["data", "convert", "--dataroot", str(world), "--version", "v1.0-synth", "--out", str(records)]) != 0:
        raise RuntimeError("could not convert the synthetic world")
    return records


def run(args: argparse.Namespace) -> int:
    data = Path(args.data).resolve() if args.data else None
    if data is not None and not (data / "manifest.json").is_file():
        print(f"vad bench train: --data {args.data} is not a records folder (no manifest.json); make one with "
              "`vad data convert` or leave --data out", file=sys.stderr)
        return 2
    import torch

    from vad.config import resolve_config

    cfg = resolve_config(args.config, args.set)  # checks the presets here, relative to the caller's folder
    # the training runs start in REPO: every path they get is absolute, so that a relative --data or --config
    # means the caller's file, never a same-named one inside the repository
    configs = [str(Path(c).resolve()) for c in args.config]
    procs = list(dict.fromkeys(args.procs))
    results = {"config": cfg.name, "batch_per_process": cfg.train.batch_size, "runs": {}}
    cuda = args.device == "cuda" or (args.device == "auto" and torch.cuda.is_available())
    with tempfile.TemporaryDirectory(prefix="vad-bench-train-") as tmp:
        tmp = Path(tmp).resolve()
        records = data if data is not None else _make_records(tmp, [])
        common = ["train", *sum((["--config", c] for c in configs), []), "--data", str(records),
                  "--no-progress", "--device", "cuda" if cuda else "cpu",
                  "--set", f"train.steps={args.steps}", "--set", "train.ckpt_every=100000",
                  "--set", "train.val_max_samples=1", *sum((["--set", s] for s in args.set), [])]
        for n in procs:
            out = tmp / f"run{n}"
            threads = max(1, (os.cpu_count() or 1) // n)
            # under torchrun `vad train` divides torch's threads (OMP_NUM_THREADS) by the world size itself:
            # give each of the n processes n times its share, so that it runs with `threads`, as reported
            env = {**os.environ, "OMP_NUM_THREADS": str(threads * n)}
            launcher = [sys.executable, "-m", "vad.cli"] if n == 1 else \
                [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={n}",
                 "-m", "vad.cli"]
            proc = subprocess.run([*launcher, *common, "--out", str(out)], cwd=REPO, env=env,
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                print(f"vad bench train: the {n}-process run failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}",
                      file=sys.stderr)
                return 1
            summary = json.loads((out / "summary.json").read_text())
            results["runs"][n] = {"samples_per_s": _rate(out, cfg.train.batch_size, n),
                                  "threads_per_process": threads,
                                  "peak_memory_mb": summary.get("peak_memory_mb", 0.0)}
    base = results["runs"][procs[0]]["samples_per_s"]
    for n in procs:
        results["runs"][n]["ratio_to_first"] = results["runs"][n]["samples_per_s"] / base
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    device = torch.cuda.get_device_name(0) if cuda else f"CPU ({os.cpu_count()} cores)"
    print(f"training throughput, {cfg.name}, batch {cfg.train.batch_size}/process, {args.steps} steps, {device}"
          + (", bf16 autocast" if cfg.train.amp == "bf16" or (cuda and cfg.train.amp == "auto") else ""))
    print(f"{'processes':>9}  {'threads':>7}  {'samples/s':>9}  {'ratio':>5}  {'peak MB':>8}")
    for n, r in results["runs"].items():
        print(f"{n:>9}  {r['threads_per_process']:>7}  {r['samples_per_s']:>9.2f}  {r['ratio_to_first']:>5.2f}"
              f"  {r['peak_memory_mb']:>8.0f}")
    return 0
