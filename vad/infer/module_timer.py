"""Wall time per named submodule, with forward pre/post hooks (the paper's module-runtime table)."""

from __future__ import annotations

import time
from collections import defaultdict

import torch
from torch import nn


class ModuleTimer:
    """Accumulates [ms] per submodule name over the forward passes run while it is attached."""

    def __init__(self, model: nn.Module, names: tuple[str, ...]) -> None:
        self.totals_ms: dict[str, float] = defaultdict(float)
        self._start: dict[str, float] = {}
        self._handles = []
        self._sync = next(model.parameters()).is_cuda
        for name in names:
            module = getattr(model, name)
            self._handles.append(module.register_forward_pre_hook(self._pre(name)))
            self._handles.append(module.register_forward_hook(self._post(name)))

    def _now(self) -> float:
        if self._sync:
            torch.cuda.synchronize()
        return time.perf_counter()

    def _pre(self, name: str):
        def hook(_module, _args):
            self._start[name] = self._now()

        return hook

    def _post(self, name: str):
        def hook(_module, _args, _out):
            self.totals_ms[name] += (self._now() - self._start.pop(name)) * 1e3

        return hook

    def reset(self) -> dict[str, float]:
        out = dict(self.totals_ms)
        self.totals_ms.clear()
        return out

    def close(self) -> None:
        for h in self._handles:
            h.remove()
