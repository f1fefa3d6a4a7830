"""The backend interface: one `solve` that returns a candidate plan; the wrapper does everything else.

`make_backend(name, cfg)` is the factory (valid names: 'qp', 'nlp'). Backends keep their problem
structures per (horizon, capacity) and reuse them across calls: only numbers are updated, warm-started.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from safety.prepare import Prepared

BACKENDS = ("qp", "nlp")


@dataclass(frozen=True)
class SolveOutput:
    plan: np.ndarray  # (T, 2) [m] candidate rear-axle waypoints
    iterations: int  # solver rounds used
    max_slack: float  # largest constraint slack of the final round (0 = all linearised rows held)
    converged: bool  # the solver reported success on its final round
    message: str = ""
    earlier: tuple[np.ndarray, ...] = ()  # earlier rounds' plans that met all their rows, latest first
    # further candidates, computed only when asked: the wrapper asks where none of the above passes the
    # verifier but braking along the raw path does (a safe plan closer to the raw one may exist)
    more: Callable[[], tuple[np.ndarray, ...]] | None = None


class Backend(Protocol):
    name: str

    def solve(self, prep: Prepared, cfg) -> SolveOutput: ...


def make_backend(name: str, cfg) -> Backend:
    if name == "qp":
        from safety.qp_backend import QPBackend

        return QPBackend(cfg)
    if name == "nlp":
        from safety.nlp_backend import NLPBackend  # casadi is heavy: imported only when used

        return NLPBackend(cfg)
    raise ValueError(f"unknown filter backend {name!r}; valid choices: {', '.join(BACKENDS)}")
