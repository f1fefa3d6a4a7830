"""`vad demo [--out DIR] [--quick]`: the whole pipeline on the synthetic world (see eval/demo.py)."""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo_out",
                   help="output folder (default demo_out, demo_out_quick with --quick); re-running with the same "
                        "settings reuses what is there, other settings are refused")
    p.add_argument("--quick", action="store_true", help="a few minutes, for CI; numbers are not meaningful")


# config sections the demo's --set reaches: its own, and its training runs' (each stage after training reads
# its settings from the checkpoint or runs with the defaults)
DEMO_SECTION = "demo"
TRAIN_SECTIONS = ("name", "seed", "data", "model", "loss", "train")
STAGE_COMMANDS = {"synth": "vad data synth", "predict": "vad predict", "filter": "vad filter", "eval": "vad eval"}


def settings_problem(configs: list[str], sets: list[str]) -> str | None:
    """Why a --config file or a --set would be silently ignored by the demo, or None (a file that cannot be
    read is a ConfigError naming it)."""
    from vad.config.loader import read_preset

    for s in sets:
        section = s.split("=", 1)[0].strip().split(".", 1)[0]
        if section not in (DEMO_SECTION, *TRAIN_SECTIONS):
            command = STAGE_COMMANDS.get(section)
            return (f"--set {s}: the demo passes --set to its training runs only ({', '.join(TRAIN_SECTIONS)}) and "
                    "reads demo.*" + (f"; run `{command}` on the demo's files with it instead" if command else ""))
    for path in configs:
        other = sorted(set(read_preset(path)) - {DEMO_SECTION})
        if other:
            return (f"--config {path}: the demo reads only its [demo] section, and this file also sets "
                    f"{', '.join(other)}; the model it trains is demo.preset (--set demo.preset=FILE to train another)")
    return None


def run(args: argparse.Namespace) -> int:
    from eval.demo import DemoError, run_demo
    from vad.config import resolve_config
    from vad.train.interrupt import exit_code, sigterm_raises

    problem = settings_problem(args.config, args.set)
    if problem:
        print(f"vad demo: {problem}", file=sys.stderr)
        return 2
    cfg = resolve_config(args.config, [s for s in args.set if s.startswith("demo.")]).demo
    passthrough = [s for s in args.set if not s.startswith("demo.")]
    out = args.out if not (args.quick and args.out == "demo_out") else "demo_out_quick"
    try:
        with sigterm_raises():  # SIGTERM as Ctrl-C: the training processes are stopped, not left running
            run_demo(out, cfg, quick=args.quick, sets=passthrough)
    except DemoError as e:
        print(f"vad demo: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:
        print("vad demo: interrupted; the same command again goes on from there (the finished stages are reused, "
              "an interrupted training resumes from its checkpoint)", file=sys.stderr)
        return exit_code(e)
    return 0
