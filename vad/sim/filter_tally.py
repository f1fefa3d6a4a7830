"""The safety filter inside a closed loop: apply it at each replanning step and keep its statistics.

Shared by `vad sim` (vad/sim/episode.py) and the highway-env benchmark (eval/highway/episode.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class FilterTally:
    statuses: dict[str, int] = field(default_factory=dict)
    solve_ms: list[float] = field(default_factory=list)
    interventions: int = 0
    replans: int = 0

    def plan(self, flt: Any, make_input, raw: np.ndarray) -> np.ndarray:
        """(T, 2) [m] the plan to track: the filter's trajectory when it gives a whole finite one, else `raw`.

        `flt` is a safety.SafetyFilter or None (no filter); `make_input()` builds its FilterInput.
        """
        self.replans += 1
        if flt is None:
            return raw
        res = flt.filter(make_input())
        self.statuses[res.status.value] = self.statuses.get(res.status.value, 0) + 1
        self.solve_ms.append(float(res.solve_ms))
        self.interventions += int(res.intervened)
        if res.trajectory.shape[0] == raw.shape[0] and np.all(np.isfinite(res.trajectory)):
            return np.asarray(res.trajectory)[:, :2]
        return raw

    def summary(self, filtered: bool) -> dict[str, Any]:
        return {
            "replans": self.replans,
            "filter_status_counts": self.statuses,
            "intervention_rate": (self.interventions / self.replans) if filtered and self.replans else None,
            "filter_ms_median": float(np.median(self.solve_ms)) if self.solve_ms else None,
            "filter_ms_p99": float(np.percentile(self.solve_ms, 99)) if self.solve_ms else None,
        }
