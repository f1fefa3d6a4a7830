"""The QP backend: sequential QP with OSQP, one problem structure per (horizon, capacity), then updates.

Variables x = [z (2T positions)] in the hard problem; every constraint row reads A_z z >= l. Where a round
has no feasible point, the soft problem adds a slack s >= 0 to every row (A_z z + s >= l), priced linearly
at `slack_weight` (minimum violation), kinematic rows 100x higher so drivability goes last. After the first
round, a trust region |z - z_k| <= radius keeps each round where its linearisation holds. A_z is kept dense
over the 2T position columns so its sparsity pattern never changes: each round only `update(q, l, Ax)`
and a warm start from the previous round (a minimum-violation round also from the duals of the plan's
last one, safety.row_packing.RowDuals). Rounds: linearise at the raw plan, then at each solution, until
the plan moves less than 1 mm or `sqp_iterations` are spent; then, where the last round was feasible and
still moved more than `sqp_refine_step`, up to `sqp_refine_rounds` (default 0) more hard rounds, which only
refine a feasible plan (one without a feasible point ends them, and its predecessor stays the plan). A round takes
its full step, and the rows hold the iterate's headings and separating directions over it, so a last step
that still moves is where the plan most often fails the verifier. Under a time budget (`prep.deadline`)
no round starts after it and OSQP stops at it; the rounds so far stay the result.
"""

from __future__ import annotations

import time

import numpy as np

from safety.backend import SolveOutput
from safety.infeasibility import certainly_infeasible
from safety.kinematic_rows import kinematic_rows
from safety.linearize import Layout, Rows, linearize
from safety.linearize_kernels import direction_matrix, separation_matrix
from safety.objective import cost_matrix, difference_matrix
from safety.osqp_structure import SOLVED, UNFINISHED, TrustRegionQP
from safety.path_speed import cached_path_problem, retime_along_path
from safety.prepare import Prepared
from safety.row_packing import RowDuals, binding_rows, pack, pack_flags, row_capacity
from safety.slack_prices import SOFT_ITER_FACTOR, pinned_slacks, slack_prices

OK_STATUS = SOLVED
# the soft problem always has a solution; an unfinished one is still a candidate (the verifier decides)
SOFT_OK = SOLVED + UNFINISHED


CAPACITY_STEPS = (2, 4, 8, 16, 32, 64)  # agent-track capacities of the cached structures


def agent_capacity(tracks: int, cfg) -> int:
    """Agent-track slots of the structure for `tracks` kept tracks: rounded up to a cached step, capped by
    the config."""
    need = min(tracks, cfg.max_agent_tracks)
    cap = next((c for c in CAPACITY_STEPS if c >= need), need)
    return max(1, min(cap, cfg.max_agent_tracks))


def layout_for(T: int, prep: Prepared, cfg) -> Layout:
    """The structure for this scene (agent_capacity of its kept tracks)."""
    return Layout(T, cfg.substeps, agent_capacity(len(prep.tracks), cfg), cfg.max_boundaries, cfg.max_dividers)


def constraint_rows(prep: Prepared, plan: np.ndarray, rows: Rows, layout: Layout, cfg
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Dense A_z (m, 2T) and l (m,) for one round."""
    inp = prep.inp
    T = layout.horizon
    t_idx, alpha = layout.row_steps()
    A_sep, l_sep = separation_matrix(t_idx, alpha, rows.sep_a, rows.sep_o, rows.sep_hl, rows.sep_hw, rows.sep_rot,
                                     rows.sep_on, rows.heading, inp.ego.rear_axle_to_center, T)
    A_dir, l_dir = direction_matrix(rows.dir_d, rows.dir_tan, rows.dir_on, T)  # already over z
    C_kin, l_kin = kinematic_rows(plan, rows.heading, inp.dt, inp.ego.speed, inp.ego.accel, cfg)
    A = np.vstack([A_sep, A_dir, C_kin @ difference_matrix(T)])
    return A, np.concatenate([l_sep, l_dir, l_kin])


def round_rows(prep: Prepared, plan: np.ndarray, layout: Layout, cfg) -> tuple[np.ndarray, np.ndarray]:
    """A round's rows around `plan` (T, 2): A_z (m, 2T) and l (m,), linearised anew; at the raw plan itself
    (bit for bit) once per scene, since the first 2-D round and the re-timing's first round (whose path
    at the raw timing is the raw plan) both start there. The arrays are shared: callers must not write
    to them."""
    raw = np.asarray(prep.inp.plan, np.float64)
    at_raw = plan.shape == raw.shape and np.array_equal(plan, raw)
    key = ("raw_rows", layout)
    if at_raw and key in prep.cache:
        return prep.cache[key]
    out = constraint_rows(prep, plan, linearize(prep, plan, cfg, layout), layout, cfg)
    if at_raw:
        prep.cache[key] = out
    return out


def qp_problem(layout: Layout, cfg, soft: bool, rows: int | None = None) -> TrustRegionQP:
    """The OSQP structure of a round over the 2T positions: `rows` linearised rows (default every row of
    the layout: separation, direction cones, kinematics), hard or soft."""
    eps = cfg.osqp_eps if not soft else max(cfg.osqp_eps, 1e-3)
    max_iter = cfg.osqp_max_iter if not soft else int(SOFT_ITER_FACTOR * cfg.osqp_max_iter)
    return TrustRegionQP(cost_matrix(layout.horizon, cfg), layout.linear_rows if rows is None else rows, soft, eps,
                         max_iter, check_termination=5)


class QPBackend:
    name = "qp"

    def __init__(self, cfg):
        self.cfg = cfg
        self._problems: dict[tuple, TrustRegionQP] = {}
        self._path_problems: dict = {}
        self._prices: dict = {}

    def problem(self, layout: Layout, soft: bool, rows: int | None = None) -> TrustRegionQP:
        key = (layout.horizon, rows, soft) if rows is not None else (layout, soft)
        if key not in self._problems:
            self._problems[key] = qp_problem(layout, self.cfg, soft, rows)
        return self._problems[key]

    def build_all(self, horizon: int) -> int:
        """Build every OSQP structure a plan of this horizon [steps] can need (each row capacity up to the
        largest layout's rows, hard and soft, for the 2-D rounds and the re-timing), so that none is built
        inside a plan's time budget (1-5 ms each). Returns how many were built."""
        cfg = self.cfg
        largest = Layout(horizon, cfg.substeps, agent_capacity(cfg.max_agent_tracks, cfg), cfg.max_boundaries,
                         cfg.max_dividers)
        before = len(self._problems) + len(self._path_problems)
        for cap in sorted({row_capacity(k) for k in range(largest.linear_rows + 1)}):
            for soft in (False, True):
                self.problem(largest, soft, cap)
                cached_path_problem(self._path_problems, largest, cfg, soft, cap)
        return len(self._problems) + len(self._path_problems) - before

    def _solve_packed(self, layout: Layout, soft: bool, raw, A_z, l_rows, plan, radius, deadline: float,
                      duals: RowDuals | None = None):
        """Solve with only the rows that can bind within the trust region (safety.row_packing); OSQP stops
        at `deadline` (time.perf_counter(), the time budget). `duals` (soft only): the RowDuals of the
        plan's last minimum-violation round, the warm start. Returns OSQP's result and the RowDuals for the
        next minimum-violation round (this solve's; `duals` where it gave none; None for a hard solve)."""
        keep = binding_rows(A_z, l_rows, plan.reshape(-1), radius)
        cap = row_capacity(int(keep.sum()))
        price = self._prices.get(layout)
        if price is None:
            price = self._prices[layout] = slack_prices(layout, self.cfg)
        A_p, l_p, price_p = pack(A_z, l_rows, price, keep, cap)
        qp = self.problem(layout, soft, cap)
        if not soft:
            return qp.solve(raw, A_p, l_p, plan, radius, price_p, deadline), None
        pinned = pack_flags(pinned_slacks(layout, A_z, l_rows, plan.reshape(-1)), keep, cap)
        y0 = None if duals is None else duals.pack(keep, qp.m, qp.ns)
        res = qp.solve(raw, A_p, l_p, plan, radius, price_p, deadline, y0, pinned)
        if res.info.status_val in SOFT_OK and res.y is not None:
            duals = RowDuals.unpack(res.y, keep, qp.m)
        return res, duals

    def solve(self, prep: Prepared, cfg, start: np.ndarray | None = None) -> SolveOutput:
        """Hard-constrained rounds; once a round is infeasible, the soft (minimum-violation) problem."""
        raw = np.asarray(prep.inp.plan, np.float64)
        T = len(raw)
        layout = layout_for(T, prep, cfg)
        plan = raw.copy() if start is None else np.asarray(start, np.float64).copy()
        soft, max_slack, rounds, step = False, 0.0, 0, 0.0
        feasible: list[np.ndarray] = []
        duals = None  # the last minimum-violation round's RowDuals: the next one's warm start
        for it in range(1, cfg.sqp_iterations + cfg.sqp_refine_rounds + 1):
            if it > cfg.sqp_iterations and (soft or step < cfg.sqp_refine_step):
                break  # refinement rounds follow a feasible round that still moved
            if it > 1 and time.perf_counter() >= prep.deadline:
                break  # the time budget is spent (cfg.time_budget_ms): no new round
            A_z, l_rows = round_rows(prep, plan, layout, cfg)
            # the first round may move anywhere (braking for a stopped car is a large correction); later
            # rounds, and every minimum-violation round, stay within the trust region where the
            # linearisation holds
            radius = np.inf if it == 1 else cfg.trust_region
            hard = False  # a row no point of the trust region satisfies: straight to minimum violation
            if not certainly_infeasible(A_z, l_rows, plan.reshape(-1), radius, cfg.osqp_eps):
                res, _ = self._solve_packed(layout, False, raw, A_z, l_rows, plan, radius, prep.deadline)
                hard = res.info.status_val in OK_STATUS
            if not hard and (it > cfg.sqp_iterations or time.perf_counter() >= prep.deadline):
                break  # a refinement round without a feasible point keeps the plan; so does a spent budget
            if not hard:  # this round's linearisation has no feasible point: minimum violation instead
                res, duals = self._solve_packed(layout, True, raw, A_z, l_rows, plan,
                                                min(radius, cfg.trust_region_soft), prep.deadline, duals)
            soft = not hard
            status = res.info.status_val
            if status not in (SOFT_OK if soft else OK_STATUS) or res.x is None or not np.all(np.isfinite(res.x)):
                return SolveOutput(plan, it, np.inf, False, f"osqp: {res.info.status}")
            nz = 2 * T
            new = res.x[:nz].reshape(T, 2)
            max_slack = float(res.x[nz:].max(initial=0.0))
            step = float(np.abs(new - plan).max())
            plan = new
            rounds = it
            if not soft:
                feasible.append(new)
            if step < 1e-3:
                break
        if rounds == 0:  # the time budget ran out inside the first round
            return SolveOutput(plan, 0, np.inf, False, "no solver round finished")
        earlier = [p for p in reversed(feasible[:-1] if not soft else feasible)]
        more = None
        if (soft or not feasible) and time.perf_counter() < prep.deadline:
            # the 2-D rounds ended without a feasible point: also re-time the raw path
            retimed, capped = retime_along_path(prep, cfg, layout, self._path_problems, round_rows)
            earlier = retimed + earlier
            if capped:  # on demand, the re-timing whose first minimum-violation solve may go anywhere
                def more() -> tuple[np.ndarray, ...]:
                    return tuple(retime_along_path(prep, cfg, layout, self._path_problems, round_rows,
                                                   first_soft_radius=np.inf)[0])
        return SolveOutput(plan, rounds, max_slack, True, "minimum-violation (soft) round" if soft else "",
                           tuple(earlier), more)
