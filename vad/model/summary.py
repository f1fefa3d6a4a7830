"""Parameters and MACs per module of a built VAD (backbone, BEV encoder, agent, map, motion, planning).

MACs are counted by `torch.utils.flop_counter.FlopCounterMode` (FLOPs / 2) for one forward pass of one
frame (batch 1, the earlier queue frames not included), on `example_inputs` of the configured image
size. Only matmuls and convolutions are counted: the bilinear sampling of deformable attention
(`grid_sample`) is not.
"""

from __future__ import annotations

from dataclasses import dataclass

from vad.model.example_inputs import example_inputs
from vad.model.vad import MODULES, VAD


@dataclass(frozen=True)
class ModuleSummary:
    name: str
    params: int  # all parameters
    trainable: int  # parameters with requires_grad
    macs: float  # multiply-accumulates of one forward pass (one frame, batch 1)


def summarize(model: VAD, image_size: tuple[int, int], cameras: int = 6) -> list[ModuleSummary]:
    from torch.utils.flop_counter import FlopCounterMode

    device = next(model.parameters()).device
    inputs = example_inputs(1, 1, image_size, cameras).to(device)
    was_training = model.training
    flags = [p.requires_grad for p in model.parameters()]
    model.eval()
    # no autograd graph: FlopCounterMode's module tracker fails on parameters that require grad under
    # torch.no_grad, so switch requires_grad off for the count instead, and restore it afterwards
    for p in model.parameters():
        p.requires_grad_(False)
    try:
        with FlopCounterMode(display=False, depth=2) as counter:
            model(inputs)
    finally:
        for p, flag in zip(model.parameters(), flags, strict=True):
            p.requires_grad_(flag)
        model.train(was_training)
    counts = counter.get_flop_counts()
    rows = []
    for name in MODULES:
        module = getattr(model, name)
        flops = sum(counts.get(f"VAD.{name}", {}).values())
        rows.append(
            ModuleSummary(
                name=name,
                params=sum(p.numel() for p in module.parameters()),
                trainable=sum(p.numel() for p in module.parameters() if p.requires_grad),
                macs=flops / 2.0,
            )
        )
    total_flops = sum(counts.get("Global", {}).values())
    rows.append(
        ModuleSummary(
            "total",
            sum(p.numel() for p in model.parameters()),
            sum(p.numel() for p in model.parameters() if p.requires_grad),
            total_flops / 2.0,
        )
    )
    return rows

