"""`vad model summary --config FILE [--json]`: parameters and MACs per module of the VAD network."""

from __future__ import annotations

import argparse
import json


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="machine-readable JSON")
    p.add_argument("--device", default="auto", help="auto (cuda if present), cpu or cuda")
    p.add_argument("--cameras", type=int, default=6, help="cameras in the example input (default 6)")


def run(args: argparse.Namespace) -> int:
    import torch

    from vad.config import resolve_config
    from vad.model.build import build_model
    from vad.model.device import device_for
    from vad.model.summary import summarize

    cfg = resolve_config(args.config, args.set)
    torch.manual_seed(cfg.seed)
    model = build_model(cfg).to(device_for(args.device))
    rows = summarize(model, cfg.data.image_size, args.cameras)
    if args.json:
        out = {
            "config": cfg.name,
            "image_size": list(cfg.data.image_size),
            "bev_size": list(cfg.model.bev_size),
            "modules": {r.name: {"params": r.params, "trainable": r.trainable, "macs": r.macs} for r in rows},
        }
        print(json.dumps(out, indent=2))
        return 0
    w, h = cfg.data.image_size
    print(f"VAD '{cfg.name}': {args.cameras} cameras x {w}x{h}, BEV {cfg.model.bev_size[0]}x{cfg.model.bev_size[1]}, "
          f"{cfg.model.backbone}, D={cfg.model.embed_dims}")
    print(f"{'module':<16}{'params':>14}{'trainable':>14}{'GMACs':>12}")
    for r in rows:
        print(f"{r.name:<16}{r.params:>14,}{r.trainable:>14,}{r.macs / 1e9:>12.3f}")
    print("MACs: one frame, batch 1, FlopCounterMode (matmuls and convolutions; grid_sample not counted)")
    return 0
