"""`vad bench data`: camera images per second, synthetic keyframes per second, converter records per second,
loader samples per second.

Times the camera renderer on the demo street (vad.synth.render_speed), generates a small synthetic world (vad.synth.generate.generate_dataset) in a temporary folder, converts it
(vad.data.convert), and reads it back through the Dataset at the configured image size. With `--dataroot`
and `--version` an existing dataset is converted instead (and nothing is rendered).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from vad.commands.arg_types import nonnegative_int, positive_int


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenes", type=positive_int, default=2, help="synthetic scenes to generate (default 2)")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the synthetic world (default 0)")
    p.add_argument("--dataroot", default=None, help="convert this dataset instead of generating one")
    p.add_argument("--version", default=None, help="its version (with --dataroot)")
    p.add_argument("--samples", type=nonnegative_int, default=16, help="samples to read through the Dataset (0: skip)")
    p.add_argument("--json", action="store_true", help="print the numbers as one JSON object")


def run(args: argparse.Namespace) -> int:
    from vad.data.nuscenes_source import DatasetError
    from vad.data.record import RecordFormatError

    if args.dataroot and not args.version:
        print("vad bench data: --dataroot needs --version", file=sys.stderr)
        return 2
    if args.version and not args.dataroot:  # it would be ignored: the synthetic world would be timed instead
        print("vad bench data: --version needs --dataroot", file=sys.stderr)
        return 2
    try:
        return _bench(args)
    except (DatasetError, RecordFormatError) as e:  # the dataset's own errors, one line each
        print(f"vad bench data: {e}", file=sys.stderr)
        return 2


def _bench(args: argparse.Namespace) -> int:
    import dataclasses

    import torch

    from vad.config import resolve_config
    from vad.data.convert import write_records
    from vad.data.dataset import RecordDataset
    from vad.data.nuscenes_source import open_dataset

    torch.set_num_threads(1)
    cfg = resolve_config(args.config, args.set)
    results: dict[str, float] = {}
    if not args.dataroot:
        from vad.synth.render_speed import render_speed

        results.update({f"render_{k}": v for k, v in render_speed().items()})
    with tempfile.TemporaryDirectory(prefix="vad-bench-data-") as tmp:
        tmp = Path(tmp)
        if args.dataroot:
            dataroot, version = Path(args.dataroot), args.version
        else:
            try:
                from vad.synth.generate import generate_dataset
            except ImportError as e:
                print(f"vad bench data: the synthetic world is not available ({e}); pass --dataroot/--version",
                      file=sys.stderr)  # fmt: skip
                return 2
            dataroot = tmp / "synth"
            synth_cfg = dataclasses.replace(cfg.synth, scenes=args.scenes, seed=args.seed)
            start = time.perf_counter()
            try:
                info = generate_dataset(dataroot, synth_cfg, progress=False)
            except ValueError as e:  # the synthetic world's refusal of its config (as `vad data synth`)
                print(f"vad bench data: {e}", file=sys.stderr)
                return 2
            seconds = time.perf_counter() - start
            version = getattr(info, "version", "v1.0-synth")
            keyframes = len(json.loads((dataroot / version / "sample.json").read_text()))
            results.update(synth_keyframes=keyframes, synth_seconds=seconds, synth_keyframes_per_s=keyframes / seconds)
        start = time.perf_counter()
        ds_open = open_dataset(dataroot, version)
        open_seconds = time.perf_counter() - start
        manifest = write_records(ds_open, tmp / "records", progress=False)
        seconds = time.perf_counter() - start - open_seconds
        n = sum(manifest.counts.values())
        results.update(records=n, open_seconds=open_seconds, convert_seconds=seconds, records_per_s=n / seconds)
        if args.samples > 0 and n > 0:
            split = max(manifest.counts, key=manifest.counts.get)
            ds = RecordDataset(tmp / "records", split, cfg.data, train=True)
            k = min(args.samples, len(ds))
            start = time.perf_counter()
            for i in range(k):
                ds[i]
            seconds = time.perf_counter() - start
            results.update(dataset_samples=k, dataset_samples_per_s=k / seconds)
    if args.json:
        print(json.dumps(results))
        return 0
    if "render_images_per_cpu_s" in results:
        print(f"camera images/s:       {results['render_images_per_cpu_s']:.0f} per CPU-second  "
              f"({results['render_ms_per_image']:.1f} ms per {results['render_width']}x{results['render_height']} "
              f"image, {results['render_agents']} agents; {results['render_images_per_wall_s']:.0f}/s wall)")
    if "synth_keyframes_per_s" in results:
        print(f"synthetic keyframes/s: {results['synth_keyframes_per_s']:.2f}  "
              f"({results['synth_keyframes']} keyframes in {results['synth_seconds']:.2f} s)")  # fmt: skip
    print(f"converter records/s:   {results['records_per_s']:.2f}  ({n} records in {results['convert_seconds']:.2f} s, "
          f"after {results['open_seconds']:.2f} s loading tables and maps)")  # fmt: skip
    if "dataset_samples_per_s" in results:
        print(f"dataset samples/s:     {results['dataset_samples_per_s']:.2f}  (image size {cfg.data.image_size}, "
              f"queue {cfg.data.queue_length}, {results['dataset_samples']} samples)")  # fmt: skip
    return 0
