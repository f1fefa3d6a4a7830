"""The NLP backend: CasADi + IPOPT, warm-started from the QP backend's solution.

Same rows as the QP (safety.linearize: separating directions, offsets, divider cones, chosen around the
current iterate), but the ego pose is exact: the heading u_t = (dp_t + delta u_ref) / |...| turns the
footprint and moves its centre with the plan (delta = 0.1 m keeps it defined while stopped, where it
follows the reference heading, and a hard row keeps a step from cancelling it), speeds are |dp_t| / dt,
heading changes are atan2 of consecutive headings, curvature and lateral acceleration are bounded on the
exact arc. Every row has a slack priced at
`slack_weight`. Separation rows more than FAR_ROW clear at the warm start are left out of a round, and
the others packed into the first row slots of their pose (`pack_rows`), so the NLP is only as large as
the rows that can bind. One `nlpsol` (expand=True, SX) per (horizon, row slots per pose), with all
numbers as parameters; each call only passes new parameter values, bounds and the warm start. IPOPT from a cold start at the raw
plan fails on hard scenes; from the QP solution it converges. The QP's plans stay behind the NLP's own as
candidates for the wrapper's verification (where IPOPT fails, the message says so). Under a time budget
(`prep.deadline`) IPOPT ends early enough that the QP's plans can still be verified (`prep.verify_s` each):
it is skipped where that time is spent and stopped before an iteration would cross it (a callback).
"""

from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np

from safety.backend import SolveOutput
from safety.linearize import Layout, Rows, linearize
from safety.objective import cost_matrix
from safety.prepare import Prepared
from safety.qp_backend import QPBackend, agent_capacity, layout_for

DELTA = 0.1  # [m] heading regularisation
FAR_ROW = 4.0  # [m] separation rows this clear at the warm start are left out of the IPOPT round
EPS = 1e-6  # [m^2] regularises the norms (the heading, the segment length)
ABS_EPS = 1e-4  # smooths |x| in the rotated footprint's half extent (over by at most 1% of a half size)
# hard rows dp_t . u_ref,t >= -HEADING_FLOOR * DELTA keep |dp_t + DELTA u_ref,t| >= (1 - HEADING_FLOOR) DELTA:
# a step 0.1 m back along the reference heading would otherwise zero the heading, shrink the rotated
# footprint to a point and free every separation row (IPOPT found it: 14 of 17 calls that hit the
# iteration limit ended there)
HEADING_FLOOR = 0.5


def _sabs(x):
    return ca.sqrt(x * x + ABS_EPS)


class _Deadline(ca.Callback):
    """IPOPT's iteration callback that stops it where the next iteration would end past `deadline`
    (time.perf_counter(); the time budget, cfg.time_budget_ms): the last iteration's time estimates the next
    one's (at the first call of a solve, only a deadline already passed stops it). Attached only where a
    budget is set (a Python call per iteration, ~0.08 ms). Setting `deadline` starts a new solve."""

    def __init__(self, nx: int, ng: int, n_par: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "lam_p": n_par, "f": 1}
        self._deadline, self._last = float("inf"), None
        self.construct("safety_nlp_deadline", {})

    @property
    def deadline(self) -> float:
        return self._deadline

    @deadline.setter
    def deadline(self, value: float) -> None:
        self._deadline, self._last = float(value), None

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        n = self.sizes.get(ca.nlpsol_out(i), 0)
        return ca.Sparsity.dense(n) if n else ca.Sparsity(0, 0)

    def eval(self, arg):
        now = time.perf_counter()
        step = 0.0 if self._last is None else now - self._last
        self._last = now
        return [1 if now + step >= self._deadline else 0]


class _NLP:
    def __init__(self, layout: Layout, cfg):
        T = layout.horizon
        R, D = layout.sep_rows, layout.dir_rows
        self.R, self.D, self.T = R, D, T
        z = ca.SX.sym("z", 2 * T)
        raw = ca.SX.sym("raw", 2 * T)
        a = ca.SX.sym("a", R, 2)
        o = ca.SX.sym("o", R)
        hl = ca.SX.sym("hl", R)
        hw = ca.SX.sym("hw", R)
        rot = ca.SX.sym("rot", R)
        dd = ca.SX.sym("dd", D, 2)
        dtan = ca.SX.sym("dtan", D)
        uref = ca.SX.sym("uref", T, 2)
        scal = ca.SX.sym("scal", 4)  # dt, speed0, accel0, rear_axle_to_center
        dt, v0, a0, rc = scal[0], scal[1], scal[2], scal[3]
        p = [z[2 * t:2 * t + 2] for t in range(T)]
        prev = [ca.DM.zeros(2)] + p[:-1]
        dp = [p[t] - prev[t] for t in range(T)]
        u = []
        for t in range(T):
            w = dp[t] + DELTA * uref[t, :].T
            u.append(w / ca.sqrt(ca.dot(w, w) + EPS))
        t_idx, alpha = layout.row_steps()
        g = []
        for r in range(R):  # separation rows
            t, al = int(t_idx[r]), float(alpha[r])
            pos = (1 - al) * prev[t] + al * p[t]
            ut = u[t]
            ar = a[r, :].T
            c = pos + rc * ut
            he_rot = hl[r] * _sabs(ca.dot(ar, ut)) + hw[r] * _sabs(-ar[0] * ut[1] + ar[1] * ut[0])
            he_fix = hl[r] * _sabs(ar[0]) + hw[r] * _sabs(ar[1])
            g.append(ca.dot(ar, c) - (rot[r] * he_rot + (1 - rot[r]) * he_fix) - o[r])
        td = np.tile(np.arange(T), layout.divider_slots)
        for k in range(D):  # direction cones
            d = dd[k, :].T
            m = ca.vertcat(-d[1], d[0])
            g.append(ca.dot(dtan[k] * d - m, dp[int(td[k])]))
        for k in range(D):
            d = dd[k, :].T
            m = ca.vertcat(-d[1], d[0])
            g.append(ca.dot(dtan[k] * d + m, dp[int(td[k])]))
        length = [ca.sqrt(ca.dot(dp[t], dp[t]) + EPS) for t in range(T)]
        v = [length[t] / dt for t in range(T)]
        vv = [v0] + v
        acc = [(vv[t + 1] - vv[t]) / dt for t in range(T)]
        aa = [a0] + acc
        jerk = [(aa[t + 1] - aa[t]) / dt for t in range(T)]
        u_prev = [ca.DM([1.0, 0.0])] + u[:-1]
        kin = []
        for t in range(T):
            dth = ca.atan2(u_prev[t][0] * u[t][1] - u_prev[t][1] * u[t][0], ca.dot(u_prev[t], u[t]))
            arc = 0.5 * (length[t] + (length[t - 1] if t else 0.0))
            vbar = 0.5 * (vv[t] + vv[t + 1])
            kin += [cfg.max_speed - v[t], ca.dot(u_prev[t], dp[t]),
                    acc[t] - cfg.min_accel, cfg.max_accel - acc[t], cfg.max_jerk - jerk[t], cfg.max_jerk + jerk[t],
                    cfg.max_curvature * arc - dth, cfg.max_curvature * arc + dth,
                    cfg.max_lat_accel * arc - vbar**2 * dth, cfg.max_lat_accel * arc + vbar**2 * dth]
        self.n_kin = len(kin)
        g = g + kin
        self.m = len(g)  # rows with a slack each
        hard = [ca.dot(uref[t, :].T, dp[t]) for t in range(T)]  # >= -HEADING_FLOOR * DELTA, no slack
        s = ca.SX.sym("s", self.m)
        H = cost_matrix(T, cfg)
        e = z - raw
        f = ca.mtimes([e.T, ca.DM(H), e]) + cfg.slack_weight * ca.sum1(s) + 1e-2 * ca.dot(s, s)
        params = ca.vertcat(raw, ca.vec(a), o, hl, hw, rot, ca.vec(dd), dtan, ca.vec(uref), scal)
        self.g_fun = ca.Function("g", [z, params], [ca.vertcat(*g)])
        opts = {"expand": True, "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.max_iter": cfg.nlp_max_iter, "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-5,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4,
                "ipopt.mumps_permuting_scaling": 0}  # MUMPS's automatic MC64 pass: ~30% of IPOPT's time here
        self.deadline = None
        if cfg.time_budget_ms > 0:  # IPOPT stops where the plan's time budget is spent
            self.deadline = _Deadline(2 * T + self.m, self.m + T, params.numel())
            opts["iteration_callback"] = self.deadline
        problem = {"x": ca.vertcat(z, s), "p": params, "f": f, "g": ca.vertcat(ca.vertcat(*g) + s, *hard)}
        if cfg.nlp_compile:  # the same functions compiled to C, cached on disk (safety.nlp_compile)
            from safety.nlp_compile import compiled_nlpsol

            self.solver = compiled_nlpsol("safety_nlp", problem, opts, cfg.nlp_cache_dir)
        else:
            self.solver = ca.nlpsol("safety_nlp", "ipopt", problem, opts)

    def params(self, raw, rows, inp) -> np.ndarray:
        return np.concatenate([raw.reshape(-1), rows.sep_a.reshape(-1, order="F"), rows.sep_o, rows.sep_hl,
                               rows.sep_hw, rows.sep_rot.astype(float), rows.dir_d.reshape(-1, order="F"),
                               rows.dir_tan, rows.heading.reshape(-1, order="F"),
                               [inp.dt, inp.ego.speed, inp.ego.accel, inp.ego.rear_axle_to_center]])


SLOT_STEPS = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128)  # row slots per pose of the cached NLPs


def separation_values(plan: np.ndarray, rows: Rows, layout: Layout, rc: float) -> np.ndarray:
    """(R,) the NLP's separation rows at `plan` (T, 2), with its exact pose (the heading of the segment,
    regularised towards the iterate's), in numpy: which rows are near enough to enter the NLP."""
    t_idx, alpha = layout.row_steps()
    prev = np.vstack([np.zeros((1, 2)), plan[:-1]])
    w = plan - prev + DELTA * rows.heading
    u = (w / np.sqrt((w * w).sum(1) + EPS)[:, None])[t_idx]
    c = (1 - alpha)[:, None] * prev[t_idx] + alpha[:, None] * plan[t_idx] + rc * u
    a = rows.sep_a
    sabs = lambda x: np.sqrt(x * x + ABS_EPS)  # noqa: E731
    he_rot = rows.sep_hl * sabs((a * u).sum(1)) + rows.sep_hw * sabs(-a[:, 0] * u[:, 1] + a[:, 1] * u[:, 0])
    he_fix = rows.sep_hl * sabs(a[:, 0]) + rows.sep_hw * sabs(a[:, 1])
    rot = rows.sep_rot.astype(float)
    return (a * c).sum(1) - (rot * he_rot + (1 - rot) * he_fix) - rows.sep_o


def slot_capacity(need: int, slots: int) -> int:
    """Row slots per pose of the packed structure for `need` rows at the busiest pose of a layout with
    `slots` (rounded up to SLOT_STEPS, never above the layout's; 1 for none)."""
    return min(next((c for c in SLOT_STEPS if c >= need), need), slots) if need else 1


def pack_rows(rows: Rows, keep: np.ndarray, layout: Layout) -> tuple[Rows, Layout]:
    """The separation rows `keep` (R,) of `rows`, moved into the first slots of their pose (row order
    slot-major, as in safety.linearize), in a layout with just enough slots per pose (SLOT_STEPS); the
    direction and kinematic rows as they are. Empty slots are off."""
    G = layout.horizon * layout.poses  # poses of one slot
    slots = layout.agent_slots + layout.boundary_slots
    k = keep.reshape(slots, G)
    rank = np.cumsum(k, axis=0) - 1  # (slots, G) the slot each kept row moves to
    cap = slot_capacity(int(k.sum(0).max(initial=0)), slots)
    packed = Layout(layout.horizon, layout.substeps, cap, 0, layout.divider_slots)
    src = np.nonzero(k.reshape(-1))[0]
    dst = rank.reshape(-1)[src] * G + src % G

    def move(x: np.ndarray, fill) -> np.ndarray:
        out = np.full((cap * G,) + x.shape[1:], fill, dtype=x.dtype)
        out[dst] = x[src]
        return out

    on = np.zeros(cap * G, bool)
    on[dst] = True
    return dataclasses.replace(rows, sep_a=move(rows.sep_a, 0.0), sep_o=move(rows.sep_o, 0.0),
                               sep_hl=move(rows.sep_hl, 0.0), sep_hw=move(rows.sep_hw, 0.0),
                               sep_rot=move(rows.sep_rot, True), sep_on=on), packed


class NLPBackend:
    name = "nlp"

    def __init__(self, cfg):
        self.cfg = cfg
        self.qp = QPBackend(cfg)
        self._problems: dict[Layout, _NLP] = {}

    def build_all(self, horizon: int) -> int:
        """Build every structure a plan of this horizon [steps] can need (each row-slot count of SLOT_STEPS
        up to the largest layout's), so that none is built inside a plan's time budget (an IPOPT structure
        takes 0.1-1 s and cannot be interrupted), and the QP warm start's (QPBackend.build_all). Returns how many
        were built."""
        cfg = self.cfg
        built = self.qp.build_all(horizon)  # the QP's warm start runs inside the budget too
        # every layout's slots per pose (safety.qp_backend.layout_for), and pack_rows's choice within them
        totals = {agent_capacity(n, cfg) + cfg.max_boundaries for n in range(cfg.max_agent_tracks + 1)}
        for cap in sorted({slot_capacity(need, slots) for slots in totals for need in range(slots + 1)}):
            packed = Layout(horizon, cfg.substeps, cap, 0, cfg.max_dividers)
            if packed not in self._problems:
                self._problems[packed] = _NLP(packed, cfg)
                built += 1
        return built

    def solve(self, prep: Prepared, cfg) -> SolveOutput:
        inp = prep.inp
        raw = np.asarray(inp.plan, np.float64)
        T = len(raw)
        layout = layout_for(T, prep, cfg)
        warm = self.qp.solve(prep, cfg)
        plan = warm.plan if warm.converged else raw.copy()
        iterations, plans, ok, msg = warm.iterations, [], False, ""
        # the QP's plans stay candidates behind the NLP's own (the wrapper verifies every one)
        qp_plans = ((warm.plan,) if warm.converged else ()) + tuple(warm.earlier)
        # under a time budget IPOPT leaves the time to verify them: never worse than the QP in the same budget
        deadline = prep.deadline - len(qp_plans) * prep.verify_s
        for _ in range(2):  # outer rounds: rows re-chosen around the NLP's own solution
            if time.perf_counter() >= deadline:
                msg = "ipopt: the time budget was spent"
                break  # the time budget is spent (cfg.time_budget_ms): no new round
            rows = linearize(prep, plan, cfg, layout)
            # separation rows already FAR_ROW clear at the warm start cannot bind near it: left out (the
            # next outer round re-chooses them around the NLP's own solution; the verifier checks all);
            # the others are packed into a structure with as few row slots as they need
            near = rows.sep_on & (separation_values(plan, rows, layout, inp.ego.rear_axle_to_center) <= FAR_ROW)
            rows, packed = pack_rows(rows, near, layout)
            if packed not in self._problems:  # the backend's own config: a structure outlives this call
                self._problems[packed] = _NLP(packed, self.cfg)
            nlp = self._problems[packed]
            par = nlp.params(raw, rows, inp)
            g0 = np.asarray(nlp.g_fun(plan.reshape(-1), par)).reshape(-1)
            sep_on = rows.sep_on
            on = np.concatenate([sep_on, rows.dir_on, rows.dir_on, np.full(nlp.n_kin, cfg.kinematics)])
            buf = np.concatenate([np.full(nlp.R, 0.0), np.zeros(2 * nlp.D), np.full(nlp.n_kin, cfg.solver_buffer)])
            lbg = np.concatenate([np.where(on, buf, -np.inf), np.full(T, -HEADING_FLOOR * DELTA)])
            s0 = np.where(on, np.maximum(buf - g0, 0.0), 0.0)
            x0 = np.concatenate([plan.reshape(-1), s0])
            lbx = np.concatenate([np.full(2 * T, -np.inf), np.zeros(nlp.m)])
            # rows without an obstacle: their slack is fixed at 0 (IPOPT then drops it from the problem)
            ubx = np.concatenate([np.full(2 * T, np.inf), np.where(on, np.inf, 0.0)])
            if nlp.deadline is not None:
                nlp.deadline.deadline = deadline
            res = nlp.solver(x0=x0, p=par, lbg=lbg, ubg=np.inf, lbx=lbx, ubx=ubx)
            stats = nlp.solver.stats()
            iterations += int(stats.get("iter_count", 0))
            x = np.asarray(res["x"]).reshape(-1)
            ok = bool(stats.get("success", False)) and np.all(np.isfinite(x))
            msg = "" if ok else f"ipopt: {stats.get('return_status', 'failed')}"
            if not ok:
                break
            new = x[:2 * T].reshape(T, 2)
            plans.append(new)
            step = float(np.abs(new - plan).max())
            plan = new
            if step < 1e-3:
                break
        if not plans:
            return SolveOutput(warm.plan, iterations, np.inf, warm.converged, f"{msg}; kept the QP warm start",
                               qp_plans[1:], warm.more)
        return SolveOutput(plans[-1], iterations, float(x[2 * T:].max(initial=0.0)), True, msg,
                           tuple(reversed(plans[:-1])) + qp_plans, warm.more)
