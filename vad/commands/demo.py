"""`vad demo [--out DIR] [--quick]`: the whole pipeline on the synthetic world (see eval/demo.py)."""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo_out",
                   help="output folder (default demo_out, demo_out_quick with --quick); re-running with the same "
                        "settings reuses what is there, other settings are refused")
    p.add_argument("--quick", action="store_true", help="a few minutes, for CI; numbers are not meaningful")


def run(args: argparse.Namespace) -> int:
    from eval.demo import DemoError, run_demo
    from vad.config import resolve_config
    from vad.train.interrupt import exit_code, sigterm_raises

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
