"""A certificate that a round's hard problem has no point OSQP could accept: bound propagation.

A hard round (rows A x >= lo, x within |x - center|_inf <= radius) that has no feasible point costs OSQP
its whole iteration budget or an infeasibility certificate, and every such outcome goes on to the
minimum-violation (soft) problem anyway. `certainly_infeasible` proves the emptiness first, where it can,
by interval bound propagation (the presolve of LP / MIP solvers): each row, given the other variables'
intervals, bounds the one it constrains (a x_j >= lo_i - largest value of the rest); sweeping the rows
tightens the intervals, and an empty interval, or a row whose largest value over them stays below its
bound, is a proof. In these problems it is mostly a chain: the plan starts at the ego state and the
kinematic rows (speed, no reversing, acceleration, jerk on differences) bound every position from t0 on,
so a car that must be passed and cannot be, or one that a braking profile cannot avoid, empties an
interval within a sweep or two, even without a trust region (the first round's).

Tolerance: a point OSQP accepts ("solved inaccurate": residuals up to 10 eps (1 + max(|Ax|, |z|))) may
violate rows and the trust region by that much, so the proof runs on the system loosened by it: every row
by twice the tolerance times (1 + |a|_1), the box by the tolerance, with the scale taken from the bounds,
the centre and, within a trust region, the rows' largest values over it. The first round's scale is the
bounds' and the centre's (a point near the plan has row values of the order of their bounds), which is
a measured rule, not a bound: the certificate never fired on a hard round OSQP solved (629 hard rounds
of 300 random plans, 8-64 agents: it proved 225 of the 426 that failed, 154 of the 195 re-timing ones).
Were it ever to, the round's soft problem would still find the feasible point where it lies within the
soft trust region (with no slack to pay, its optimum there is the hard one), and the verifier decides.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from safety.row_packing import INACTIVE

SWEEPS = 4  # passes over the rows: of the 226 proofs that 30 find on the rounds above, 1 / 2 / 3 find 191 / 217 / 225


@njit(cache=True)
def _tighten(a: float, j: int, bound: float, lo: np.ndarray, hi: np.ndarray) -> bool:  # pragma: no cover
    """a x_j >= bound: raise lo_j or lower hi_j; whether it changed."""
    b = bound / a
    if a > 0.0:
        if b > lo[j] + 1e-12 * (1.0 + abs(b)):
            lo[j] = b
            return True
    elif b < hi[j] - 1e-12 * (1.0 + abs(b)):
        hi[j] = b
        return True
    return False


@njit(cache=True)
def _propagate(A: np.ndarray, need: np.ndarray, lo: np.ndarray, hi: np.ndarray, sweeps: int
               ) -> bool:  # pragma: no cover (compiled)
    """Whether rows A x >= need (need <= INACTIVE: no row) have no x in [lo, hi] (tightened in place)."""
    m, n = A.shape
    for _ in range(sweeps):
        changed = False
        for i in range(m):
            if need[i] <= INACTIVE:
                continue
            top, unbounded, k = 0.0, 0, -1  # largest value of the row over the box, its infinite terms
            for j in range(n):
                a = A[i, j]
                if a == 0.0:
                    continue
                v = a * hi[j] if a > 0.0 else a * lo[j]
                if np.isinf(v):
                    unbounded += 1
                    k = j
                else:
                    top += v
            if unbounded == 0:
                if top < need[i]:
                    return True
                for j in range(n):
                    a = A[i, j]
                    if a != 0.0:
                        rest = top - (a * hi[j] if a > 0.0 else a * lo[j])
                        if _tighten(a, j, need[i] - rest, lo, hi):
                            changed = True
                            if lo[j] > hi[j]:
                                return True
            elif unbounded == 1:
                if _tighten(A[i, k], k, need[i] - top, lo, hi):
                    changed = True
                    if lo[k] > hi[k]:
                        return True
        if not changed:
            return False
    return False


@njit(cache=True)
def _loosened(A: np.ndarray, lo: np.ndarray, center: np.ndarray, radius: float, eps: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover (compiled)
    """The rows' loosened bounds and the loosened box (see the module docstring)."""
    m, n = A.shape
    a1 = np.zeros(m)
    scale = 1.0
    cmax = 0.0
    for j in range(n):
        cmax = max(cmax, abs(center[j]))
    finite_box = np.isfinite(radius)
    scale = max(scale, cmax + radius + 1.0 if finite_box else cmax + 1.0)
    for i in range(m):
        ac = 0.0
        for j in range(n):
            a1[i] += abs(A[i, j])
            ac += A[i, j] * center[j]
        if lo[i] > INACTIVE:
            scale = max(scale, abs(lo[i]))
            if finite_box:
                scale = max(scale, abs(ac) + (radius + 1.0) * a1[i])  # bounds |Ax| near the box
    tol = 10.0 * eps * (1.0 + scale)
    need = np.full(m, -np.inf)
    for i in range(m):
        if lo[i] > INACTIVE:
            need[i] = lo[i] - 2.0 * tol * (1.0 + a1[i])
    r = radius + tol if finite_box else np.inf
    return need, center - r, center + r


def certainly_infeasible(A: np.ndarray, lo: np.ndarray, center: np.ndarray, radius: float, eps: float) -> bool:
    """Whether rows A x >= lo (A (m, n), lo (m,); lo <= INACTIVE: unused) have no point within OSQP's
    acceptance tolerance (eps: its eps_abs = eps_rel) of the box |x - center|_inf <= radius (radius may be
    infinite). True is a proof (up to the tolerance's scale, see the module docstring); False is no claim."""
    A = np.ascontiguousarray(A, np.float64)
    need, box_lo, box_hi = _loosened(A, np.asarray(lo, np.float64), np.asarray(center, np.float64).reshape(-1),
                                     float(radius), float(eps))
    return bool(_propagate(A, need, box_lo, box_hi, SWEEPS))
