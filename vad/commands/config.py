"""`vad config --config FILE [--set ...] [--json]`: print the resolved config."""

from __future__ import annotations

import argparse
import json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="machine-readable JSON (default: TOML-like listing)")


def run(args: argparse.Namespace) -> int:
    from vad.config import config_to_dict, resolve_config

    cfg = config_to_dict(resolve_config(args.config, args.set))
    if args.json:
        print(json.dumps(cfg, indent=2, sort_keys=False))
        return 0
    for section, values in cfg.items():
        if isinstance(values, dict):
            print(f"[{section}]")
            for k, v in values.items():
                print(f"{k} = {json.dumps(v)}")
            print()
        else:
            print(f"{section} = {json.dumps(values)}")
    return 0
