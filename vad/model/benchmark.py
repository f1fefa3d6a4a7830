"""Inference latency of VAD per module (the paper's module-runtime table) and frames per second.

One frame per call (batch 1 by default): as at inference, where the previous BEV comes from the
previous call, the earlier queue frames are not re-encoded; temporal self-attention still runs (with
the BEV queries standing in for the missing previous BEV), so its cost is counted. bf16 autocast on CUDA.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import torch

from vad.model.example_inputs import example_inputs
from vad.model.module_timer import ModuleTimer
from vad.model.vad import MODULES, VAD


@dataclass(frozen=True)
class BenchResult:
    device: str  # e.g. "cpu (2 threads)" or the CUDA device name
    dtype: str  # "float32" or "bfloat16 autocast"
    batch: int
    iters: int
    module_ms: dict[str, float]  # median per module
    total_ms: float  # median wall time of the whole forward
    fps: float  # batch / total


def bench_model(model: VAD, image_size: tuple[int, int], batch: int = 1, warmup: int = 2, iters: int = 5,
                bf16: bool | None = None, cameras: int = 6) -> BenchResult:
    device = next(model.parameters()).device
    cuda = device.type == "cuda"
    use_bf16 = cuda if bf16 is None else bf16
    inputs = example_inputs(batch, 1, image_size, cameras).to(device)
    model.eval()
    per_module: dict[str, list[float]] = {n: [] for n in MODULES}
    totals: list[float] = []
    with torch.inference_mode(), torch.autocast(device.type, dtype=torch.bfloat16, enabled=use_bf16):
        for i in range(warmup + iters):
            with ModuleTimer(model, MODULES) as timer:
                if cuda:
                    torch.cuda.synchronize()
                t0 = time.perf_counter()
                model(inputs)
                if cuda:
                    torch.cuda.synchronize()
                total = (time.perf_counter() - t0) * 1e3
            if i >= warmup:
                totals.append(total)
                for n in MODULES:
                    per_module[n].append(timer.ms[n])
    name = torch.cuda.get_device_name(device) if cuda else f"cpu ({torch.get_num_threads()} threads)"
    total_ms = statistics.median(totals)
    return BenchResult(
        device=name,
        dtype="bfloat16 autocast" if use_bf16 else "float32",
        batch=batch,
        iters=iters,
        module_ms={n: statistics.median(v) for n, v in per_module.items()},
        total_ms=total_ms,
        fps=batch * 1e3 / total_ms,
    )
