"""A plan's time budget (`FilterConfig.time_budget_ms`) as a bound on the whole call: the search ends early
enough that verifying what it found and the braking profile still fit.

The wrapper's work after the search is verifications (each candidate it may return, and braking along the
raw path, the fallback that is always verified). Their cost is this scene's own: the raw plan's
verification, timed at the start of the call, estimates each later one (later ones reuse its per-scene
values and are cheaper, so the estimate errs on the safe side), and each candidate's measured verification
replaces it. The search therefore ends `reserve` before the budget: one candidate and braking. After it, a
candidate is verified only where it and braking's verification still fit; the ones left are dropped (they
cannot be returned unverified). What cannot be cut is the raw plan's verification, and a verification
that has begun: a budget below about two of them is exceeded by their time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass


@dataclass
class TimeBudget:
    end: float = math.inf  # time.perf_counter() by which the call should return; inf = no budget
    verify_s: float = 0.0  # [s] the estimated cost of one verification (the last one measured)
    skipped: int = 0  # candidates left unverified because they no longer fit

    @classmethod
    def start(cls, start: float, budget_ms: float, raw_verify_s: float) -> TimeBudget:
        """The budget of a call that began at `start` (time.perf_counter()); `budget_ms` 0 = none;
        `raw_verify_s` [s]: how long the raw plan's verification took."""
        end = start + 1e-3 * budget_ms if budget_ms > 0 else math.inf
        return cls(end, raw_verify_s)

    @property
    def limited(self) -> bool:
        return self.end < math.inf

    def search_end(self) -> float:
        """When the backend's search must stop (its `prep.deadline`): before the end by one candidate's
        verification and braking's."""
        return self.end - 2.0 * self.verify_s if self.limited else math.inf

    def fits(self, braking_pending: bool = True) -> bool:
        """Whether one more candidate's verification fits, with braking's still to come where pending."""
        if not self.limited:
            return True
        need = self.verify_s * (2.0 if braking_pending else 1.0)
        return time.perf_counter() + need <= self.end

    def measured(self, seconds: float) -> None:
        """A verification took `seconds`: the estimate for the next ones."""
        self.verify_s = seconds
