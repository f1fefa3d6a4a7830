"""`vad filter`: run plans through the safety filter, JSON lines in, JSON lines out.

    vad filter --scenes IN.jsonl --out OUT.jsonl [--backend qp|nlp] [--workers N] [--no-warm-up] [--set filter.key=value]
    vad filter --preds PREDS.jsonl --out FILTERED.jsonl     (a `vad predict` file: its lines are scene lines)

`--workers N` filters on N processes (safety.parallel): the same lines in the same order (each plan's
`solve_ms` is its own call's wall time inside its worker). Each process first warms its filter up
(`SafetyFilter.warm_up`, a few built-in scenes at the first scene's horizon: the compiled code loaded, the
usual problem structures built), so that `solve_ms` is the per-plan latency of a running filter; the
summary line gives the warm-up's time, the status counts and how many returned and raw plans the real
footprint hits an agent in. `--no-warm-up` times the first plan cold instead.

A line that cannot be parsed becomes an `invalid_input` line with the reason (file, line, field); nothing is
dropped. The output is written under a temporary name and renamed when complete. Checked before the work,
each an error (exit 2): an input that is no file, an input without any line (an empty file, as `vad eval`
refuses an empty predictions file), an `--out` that is a folder or lies under a file.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenes", metavar="IN.jsonl", help="scene lines (docs/scene_format.md)")
    src.add_argument("--preds", metavar="PREDS.jsonl", help="predictions file of `vad predict`")
    parser.add_argument("--out", required=True, metavar="OUT.jsonl", help="filtered plans, one line per input")
    parser.add_argument("--backend", choices=("qp", "nlp"), default=None, help="overrides filter.backend")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="parallel filter processes (default 1; the output does not depend on it)")
    parser.add_argument("--no-warm-up", action="store_true",
                        help="skip the warm-up: the first plan's solve_ms then includes loading the compiled code")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _input_problem(path) -> str | None:
    if path.is_dir():
        return f"{path}: is a folder, not a file"
    if not path.is_file():
        return f"{path}: no such file"
    return None


def run(args: argparse.Namespace) -> int:
    from collections import Counter
    from pathlib import Path

    import numpy as np
    from tqdm import tqdm

    from safety import FilterResult, FilterStatus, Margins, SafetyFilter
    from safety.poses import trajectory
    from safety.scene_io import count_lines, read_scenes, result_to_json, write_jsonl
    from vad.config import resolve_config
    from vad.output_paths import input_problem, output_problem

    cfg = resolve_config(args.config, args.set).filter
    if args.backend:
        cfg = dataclasses.replace(cfg, backend=args.backend)
    path = Path(args.scenes or args.preds)
    if args.workers < 1:
        print(f"vad filter: --workers {args.workers}: must be >= 1", file=sys.stderr)
        return 2
    problem = (_input_problem(path) or output_problem("--out", args.out)
               or input_problem("--out", args.out, {"--scenes" if args.scenes else "--preds": path}))
    if problem:
        print(f"vad filter: {problem}", file=sys.stderr)
        return 2
    try:
        total = count_lines(path)
    except UnicodeDecodeError as e:
        print(f"vad filter: {path}: not UTF-8 text ({e})", file=sys.stderr)
        return 2
    if not total:
        print(f"vad filter: {path}: no scene lines (the file is empty)", file=sys.stderr)
        return 2
    filt = SafetyFilter(cfg)
    counts: Counter = Counter()
    hits: Counter = Counter()  # plans whose real footprint hits an agent after t0 (returned, raw)
    nan = Margins(*(4 * [float("nan")]))

    warmed: list[str] = []  # what the summary line says of the warm-up, once it has happened

    def results():
        lines = read_scenes(path)  # streamed on one process; read whole for the workers
        solved = None
        if args.workers > 1:
            from safety.parallel import filter_parallel

            lines = list(lines)
            scenes = [line.scene for line in lines if line.scene is not None]
            if len(scenes) > 1:
                warm = None if args.no_warm_up else (scenes[0].horizon, float(scenes[0].dt))
                solved = filter_parallel(cfg, scenes, args.workers, warm)
                if warm is not None:
                    warmed.append("each worker warmed up first, not in solve_ms")
        for line in tqdm(lines, desc=f"filter ({cfg.backend})", unit="plan", total=total, disable=args.quiet):
            if line.scene is None:
                plan = line.plan if line.plan is not None else np.zeros((0, 2))
                r = FilterResult(line.token, cfg.backend, FilterStatus.INVALID_INPUT, trajectory(plan, line.dt), False,
                                 0.0, 0, nan, nan, False, line.error)
            else:
                if solved is None and not warmed and not args.no_warm_up:
                    ms = filt.warm_up(line.scene.horizon, float(line.scene.dt))
                    warmed.append(f"warm-up {ms / 1e3:.1f} s, not in solve_ms")
                r = filt.filter(line.scene) if solved is None else next(solved)
            counts[r.status.value] += 1
            hits["returned"] += r.margins.collides(cfg)  # NaN (invalid input): neither
            hits["raw"] += r.raw_margins.collides(cfg)
            yield result_to_json(r)

    try:
        n = write_jsonl(args.out, results())
    except OSError as e:  # the error names the file (the input or --out)
        print(f"vad filter: {e}", file=sys.stderr)
        return 2
    summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    hit = (f"the real footprint hits an agent in {hits['returned']} returned plans ({hits['raw']} raw)"
           if cfg.agents else "agents not checked (filter.agents = false)")
    print(f"vad filter: {n} plans -> {args.out} ({summary}); {hit}" + "".join(f"; {w}" for w in warmed))
    return 0
