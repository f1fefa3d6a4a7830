"""Wall-clock time per top-level VAD module (forward hooks; CUDA synchronised around each module)."""

from __future__ import annotations

import time
from collections import defaultdict

import torch
from torch import nn


class ModuleTimer:
    """`with ModuleTimer(model, names) as t: model(x)` -> `t.ms[name]` summed over the calls inside."""

    def __init__(self, model: nn.Module, names: tuple[str, ...]):
        self.model, self.names = model, names
        self.ms: dict[str, float] = defaultdict(float)
        self._start: dict[str, float] = {}
        self._handles: list = []
        self._cuda = next(model.parameters()).device.type == "cuda"

    def _sync(self) -> None:
        if self._cuda:
            torch.cuda.synchronize()

    def __enter__(self) -> ModuleTimer:
        for name in self.names:
            module = getattr(self.model, name)
            self._handles.append(module.register_forward_pre_hook(self._pre(name)))
            self._handles.append(module.register_forward_hook(self._post(name)))
        return self

    def __exit__(self, *exc: object) -> None:
        for h in self._handles:
            h.remove()
        self._handles.clear()

    def _pre(self, name: str):
        def hook(_module, _args):
            self._sync()
            self._start[name] = time.perf_counter()

        return hook

    def _post(self, name: str):
        def hook(_module, _args, _out):
            self._sync()
            self.ms[name] += (time.perf_counter() - self._start[name]) * 1e3

        return hook
