"""`vad data synth --out DIR --scenes N --seed S [--image-size W H]`: write the synthetic nuScenes-format world."""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="dataset folder to create (the devkit's dataroot)")
    p.add_argument("--scenes", type=int, default=None, help="number of ~20 s scenes (default: synth.scenes)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: synth.seed)")
    p.add_argument("--image-size", type=int, nargs=2, metavar=("W", "H"), default=None,
                   help="camera image size in pixels (default: synth.image_size)")
    p.add_argument("--version", default=None, help="table folder name, 'v1.0-<name>' (default: v1.0-synth)")
    p.add_argument("--workers", type=int, default=None, help="parallel processes (default: synth.workers)")
    p.add_argument("--overwrite", action="store_true", help="replace DIR if it already holds files")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import sys

    from vad.config import resolve_config
    from vad.synth.generate import generate_dataset

    cfg = resolve_config(args.config, args.set).synth
    changes = {k: v for k, v in (("scenes", args.scenes), ("seed", args.seed), ("version", args.version),
                                 ("workers", args.workers)) if v is not None}
    if args.image_size is not None:
        changes["image_size"] = (int(args.image_size[0]), int(args.image_size[1]))
    cfg = dataclasses.replace(cfg, **changes)
    try:
        summary = generate_dataset(args.out, cfg, progress=not args.quiet, overwrite=args.overwrite)
    except (ValueError, FileExistsError) as e:
        print(f"vad data synth: {e}", file=sys.stderr)
        return 2
    print(
        f"wrote {summary.scenes} scenes, {summary.keyframes} keyframes, {summary.images} images, "
        f"{summary.annotations} annotations ({', '.join(summary.locations)}) to {summary.out_dir} "
        f"as {summary.version} in {summary.seconds:.1f} s ({summary.keyframes / max(summary.seconds, 1e-9):.1f} "
        f"keyframes/s; {summary.redraws} scene redraws{'' if summary.renderer else '; grey images: no renderer'})"
    )
    if summary.unsafe_scenes:
        print(f"vad data synth: warning: in {summary.unsafe_scenes} scenes the ego still collides or leaves the road "
              "(see 'checks' in synth/truth.json)", file=sys.stderr)
    return 0
