"""One reusable OSQP structure for a trust-region round, hard or soft (the QP rounds and the re-timing).

Variables x (n) with the quadratic objective (x - raw)^T H (x - raw); rows A x >= l over a fixed row
capacity (dense over the n columns, so the sparsity pattern never changes), then n trust-region rows
|x - center| <= radius. The soft problem adds a slack s >= 0 to every linearised row (A x + s >= l),
priced linearly per solve (safety.slack_prices) plus 1e-2 s^2, or pinned at 0 (a hard row of the soft
problem). Set up once, then each solve only
updates q, l, u and A's values and warm-starts at the centre with the duals it is given, zero by default
(the rows are packed anew each round, so the structure's own last duals belong to other rows, often of
another scene; the caller maps a round's duals to the next one's rows, safety.row_packing.RowDuals).

A solve depends on nothing but its own numbers (a plan is the same alone, after other plans, or on another
worker process), bit for bit. Two pieces of OSQP state carried over otherwise:
- the step size rho: OSQP adapts it during a solve and keeps the adapted value for the next solve of the
  structure (measured: plans of one scene up to 1.1 m apart alone or after others); the initial rho is put
  back before a solve wherever the previous one changed it (`rho_updates` > 0; the reset refactorises the
  KKT matrix, so it is skipped otherwise);
- the data scaling: a matrix update unscales the stored data with the previous scaling, recomputes the
  scaling (Ruiz equilibration, and the cost scale from P and q) and scales again, so the numbers OSQP
  solved with differed in their last bits with the previous solve's data; its iterations grew that to
  ~1e-5 m in the plans, and the NLP's warm start into other IPOPT outcomes (100 random plans gave 38 or 35
  solved with the order they were filtered in). Each solve first loads its own matrices with a zero cost,
  which fixes the scaling from exact numbers (the previous solve's are all replaced), then its cost and
  bounds with the same matrices: one more matrix update (a KKT refactorisation, 60-140 us a solve).
"""

from __future__ import annotations

import math
import time

import numpy as np
import osqp
import scipy.sparse as sp

NO_TIME_LIMIT = 1e10  # [s] OSQP's default time limit
SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
UNFINISHED = (osqp.SolverStatus.OSQP_MAX_ITER_REACHED, osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED)  # an iterate
INF = osqp.constant("OSQP_INFTY")  # OSQP reads bounds beyond this as infinite; finite huge ones hurt its scaling


class TrustRegionQP:
    def __init__(self, H: np.ndarray, rows: int, soft: bool, eps: float, max_iter: int,
                 check_termination: int | None = None):
        """H (n, n) cost matrix; `rows`: linearised-row capacity; OSQP's eps_abs = eps_rel = eps and
        max_iter; check_termination: OSQP's (None: its default)."""
        n = H.shape[0]
        self.H, self.n, self.m_lin, self.soft = H, n, rows, soft
        self.m = rows + n  # linearised rows, then the trust region
        self.ns = rows if soft else 0  # slacks on every linearised row; the trust region stays hard
        m, ns = self.m, self.ns
        blocks = [sp.csc_matrix(2 * H)] + ([sp.identity(ns) * 1e-2] if soft else [])
        self.P = sp.triu(sp.block_diag(blocks, format="csc"), format="csc")
        # the dense position block with an explicit full pattern, identity blocks for the slacks
        Az = sp.csc_matrix((np.ones(m * n), (np.tile(np.arange(m), n), np.repeat(np.arange(n), m))),
                           shape=(m + ns, n))
        if soft:
            eye = sp.identity(ns, format="csc")
            self.A = sp.hstack([Az, sp.vstack([eye, sp.csc_matrix((m - ns, ns)), eye], format="csc")], format="csc")
        else:
            self.A = Az
        self.A.sort_indices()
        extra = {} if check_termination is None else {"check_termination": check_termination}
        self.solver = osqp.OSQP()
        self.solver.setup(self.P, np.zeros(n + ns), self.A, np.full(m + ns, -np.inf), np.full(m + ns, np.inf),
                          eps_abs=eps, eps_rel=eps, max_iter=max_iter, eps_prim_inf=1e-4, polishing=False,
                          verbose=False, warm_starting=True, **extra)
        self._rho0 = float(self.solver.settings.rho)
        self._zero_q, self._Px = np.zeros(n + ns), self.P.data.copy()  # see the data scaling above
        self._rho_changed = False
        self._time_limited = False  # OSQP's time limit is set (a deadline); put back before a solve without one
        # a solve's vectors and A's values, refilled in place (OSQP copies what it is given): A in CSC order,
        # column by column: a position column holds the linearised rows' coefficients, then its
        # trust-region unit row; the slack columns' ones, the slack bounds' 0 and the rows' +inf stay
        self._q, self._x0, self._y0 = np.zeros(n + ns), np.zeros(n + ns), np.zeros(m + ns)
        self._lo, self._u = np.zeros(m + ns), np.full(m + ns, np.inf)
        self._Ax = np.ones(m * n + 2 * ns)
        self._Ax_pos = self._Ax[:m * n].reshape(n, m)
        self._Ax_pos[:, rows:] = np.eye(n)

    def solve(self, raw: np.ndarray, A_rows: np.ndarray, l_rows: np.ndarray, center: np.ndarray | None = None,
              radius: float = np.inf, price: np.ndarray | None = None, deadline: float = math.inf,
              duals: np.ndarray | None = None, pinned: np.ndarray | None = None):
        """One solve: A_rows (m_lin, n) x >= l_rows, x within `radius` per coordinate of `center` (n values,
        any shape; default the origin). `price` (m_lin,): the slack price per row, required when soft.
        `deadline` (time.perf_counter()): OSQP stops there (status time limit reached), the time budget.
        `duals` (m + ns,): OSQP's dual warm start in its row order (linearised rows, trust region, slack
        bounds; default zero). `pinned` (m_lin,) bool, soft only: rows whose slack is held at 0 (hard rows
        of the soft problem, safety.slack_prices.pinned_slacks)."""
        if self.soft and price is None:
            raise ValueError("the soft problem needs the slack price of every row")
        n, k, m = self.n, self.m_lin, self.m
        r = min(radius, INF)
        c = np.zeros(n) if center is None else np.asarray(center).reshape(-1)
        q, lo, u, x0 = self._q, self._lo, self._u, self._x0
        q[:n] = -2.0 * self.H @ np.asarray(raw).reshape(-1)
        np.maximum(l_rows, -INF, out=lo[:k])
        lo[k:m] = c - r
        u[k:m] = c + r
        self._Ax_pos[:, :k] = A_rows.T
        if self.soft:
            q[n:] = price
            u[m:] = np.inf if pinned is None else np.where(pinned, 0.0, np.inf)
        self.solver.update(q=self._zero_q, Ax=self._Ax, Px=self._Px)  # the scaling from exact numbers only
        self.solver.update(q=q, l=lo, u=u, Ax=self._Ax)
        x0[:n] = c
        self.solver.warm_start(x=x0, y=self._y0 if duals is None else duals)
        if self._rho_changed:
            self.solver.update_settings(rho=self._rho0)
        if deadline < math.inf or self._time_limited:
            limit = max(deadline - time.perf_counter(), 1e-6) if deadline < math.inf else NO_TIME_LIMIT
            self.solver.update_settings(time_limit=limit)
            self._time_limited = deadline < math.inf
        res = self.solver.solve(raise_error=False)
        self._rho_changed = int(getattr(res.info, "rho_updates", 1)) > 0
        return res
