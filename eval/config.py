"""Settings of `vad eval` (metrics, plots)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EvalConfig:
    num_plots: int = 8  # samples plotted per report
