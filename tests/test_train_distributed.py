"""Process-group set-up of `vad train` under torchrun: every tensor the loop sends has a backend."""

from __future__ import annotations

import torch
import torch.distributed as dist
from torch.distributed.distributed_c10d import BackendConfig

from vad.train import distributed


def test_a_gpu_group_also_carries_cpu_tensors(monkeypatch):
    # the loss normalisers and the time-budget flag are CPU tensors: a group of nccl alone has no backend for
    # them ("No backend type associated with device type cpu") and the first step fails on GPUs
    seen = {}
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "0")
    monkeypatch.setenv("LOCAL_RANK", "0")
    monkeypatch.setattr(torch.cuda, "set_device", lambda _i: None)
    monkeypatch.setattr(dist, "is_initialized", lambda: False)
    monkeypatch.setattr(dist, "init_process_group", lambda backend, **kw: seen.setdefault("backend", backend))
    info = distributed.init_distributed("cuda")
    assert info.device.type == "cuda" and info.world_size == 2
    devices = BackendConfig(seen["backend"]).get_device_backend_map()
    assert devices["cuda"] == "nccl"
    assert "cpu" in devices


def test_a_cpu_group_is_gloo(monkeypatch):
    seen = {}
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setattr(dist, "is_initialized", lambda: False)
    monkeypatch.setattr(dist, "init_process_group", lambda backend, **kw: seen.setdefault("backend", backend))
    distributed.init_distributed("cpu")
    assert BackendConfig(seen["backend"]).get_device_backend_map()["cpu"] == "gloo"
