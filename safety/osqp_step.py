"""OSQP's step size (rho) put back before every solve of a reused problem structure.

OSQP adapts rho during a solve and keeps the adapted value for the next solve of the same structure, so
the result of a scene would depend on which scenes that structure solved before (measured: plans of the
same scene up to 1.1 m apart when filtered alone or after others). `StepSize` restores the value the
structure was set up with wherever the previous solve changed it (rho_updates > 0); the reset
refactorises the KKT matrix, so it is skipped when nothing changed.
"""

from __future__ import annotations


class StepSize:
    def __init__(self, solver):
        self.solver = solver
        self.initial = float(solver.settings.rho)
        self.changed = False

    def reset(self) -> None:
        """Before a solve: the initial rho again, if the previous solve adapted it."""
        if self.changed:
            self.solver.update_settings(rho=self.initial)
            self.changed = False

    def seen(self, result):
        """After a solve: note whether it adapted rho; returns the result."""
        self.changed = self.changed or int(getattr(result.info, "rho_updates", 1)) > 0
        return result
