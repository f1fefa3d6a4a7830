"""Compiled loops of a solver round's rows (numba; safety.linearize and safety.qp_backend build on them).

At a few hundred box pairs and map points per round numpy's per-call overhead, not the arithmetic, set the
round's cost, so the inner parts are loops here, with the same arithmetic as the numpy they replaced:
- `agent_separation`: per agent and solver pose, the separating-axis value and axis of the real and of the
  inflated ego box against the agent box, then the axes made consistent along the plan (an overlapping
  pose, or one clear on the far side, keeps the last separated pose's axis, or before any the axis that
  separates the ego standing at t0), and the separation along the kept axis;
- `agent_choice` / `agent_slots`: per row the tighter of the real and the inflated requirement, and the
  slots of the agents with the least slack (the ordering itself stays numpy's argsort);
- `nearest_per_polyline` / `boundary_slots`: per pose group and polyline, the smallest ego-box-to-point
  distance and the first point reaching it; the boundary slots of the nearest polylines;
- `separation_matrix` / `direction_matrix`: the QP's dense rows over the positions z from the linearised
  separation rows and direction cones (safety.qp_backend.constraint_rows);
- `solver_poses` / `divider_slots`: an iterate's solver poses, and the direction slots of each interval's
  nearest dividers (the ordering itself stays numpy's argsort).
Callers own the shapes; nothing here allocates beyond its outputs.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _support(ax, ay, yaw_c, yaw_s, hl, hw):  # pragma: no cover
    """A box's half-extent along the unit axis (ax, ay) (safety.separation.half_extent)."""
    return hl * abs(ax * yaw_c + ay * yaw_s) + hw * abs(-ax * yaw_s + ay * yaw_c)


@njit(cache=True, inline="always")
def _sat(ex, ey, ye, hle, hwe, ox, oy, yo, hlo, hwo):  # pragma: no cover
    """(value, axis x, axis y): the largest gap over the four edge normals, the axis oriented towards the
    ego (safety.separation.box_separation; the first of equal gaps wins)."""
    ce, se, co, so = np.cos(ye), np.sin(ye), np.cos(yo), np.sin(yo)
    dx, dy = ex - ox, ey - oy
    best, bx, by = -np.inf, 0.0, 0.0
    for k in range(4):
        if k == 0:
            ax, ay = ce, se
        elif k == 1:
            ax, ay = -se, ce
        elif k == 2:
            ax, ay = co, so
        else:
            ax, ay = -so, co
        proj = ax * dx + ay * dy
        gap = abs(proj) - _support(ax, ay, ce, se, hle, hwe) - _support(ax, ay, co, so, hlo, hwo)
        if gap > best:
            sign = 1.0 if proj >= 0 else -1.0
            best, bx, by = gap, ax * sign, ay * sign
    return best, bx, by


@njit(cache=True, inline="always")
def _along(ax, ay, ex, ey, ye, hle, hwe, ox, oy, yo, hlo, hwo):  # pragma: no cover
    """Separation of the two boxes along the unit axis (ax, ay) (oriented towards the ego)."""
    return (ax * (ex - ox) + ay * (ey - oy) - _support(ax, ay, np.cos(ye), np.sin(ye), hle, hwe)
            - _support(ax, ay, np.cos(yo), np.sin(yo), hlo, hwo))


@njit(cache=True)
def agent_separation(ego_ctr, ego_yaw, agent_ctr, agent_yaw, agent_hl, agent_hw, hl, hw, ihl, ihw, centre,
                     real_ax0, infl_ax0, consistent):  # pragma: no cover
    """Rows of the real (hl, hw) and the inflated (ihl, ihw) ego box against every agent box.

    ego_ctr (P, 2) box centres and ego_yaw (P,) at the P solver poses in time order; agent_ctr (A, P, 2),
    agent_yaw (A, P), agent_hl / agent_hw (A,) half sizes. `centre`: the inflated rows use fixed t0 axes and
    a point agent (the centre-distance rule). real_ax0 / infl_ax0 (A, P, 2): the t0 axes (read only where
    `consistent`). Returns real (A, P), real_ax (A, P, 2), infl (A, P), infl_ax (A, P, 2); without
    `consistent`, each pose's own separating axis and value.
    """
    A, P = agent_ctr.shape[0], agent_ctr.shape[1]
    real = np.empty((A, P))
    infl = np.empty((A, P))
    real_ax = np.empty((A, P, 2))
    infl_ax = np.empty((A, P, 2))
    for i in range(A):
        for which in range(2):
            inflated = which == 1
            bl, bw = (ihl, ihw) if inflated else (hl, hw)
            al, aw = (0.0, 0.0) if inflated and centre else (agent_hl[i], agent_hw[i])
            lx, ly, seen = 0.0, 0.0, False  # the last separated pose's axis
            for p in range(P):
                ye = 0.0 if inflated and centre else ego_yaw[p]
                yo = 0.0 if inflated and centre else agent_yaw[i, p]
                ex, ey = ego_ctr[p, 0], ego_ctr[p, 1]
                ox, oy = agent_ctr[i, p, 0], agent_ctr[i, p, 1]
                v, ax, ay = _sat(ex, ey, ye, bl, bw, ox, oy, yo, al, aw)
                if consistent:
                    flipped = seen and ax * lx + ay * ly < 0.0  # on the far side: it passed through
                    if v >= 0.0 and not flipped:
                        lx, ly, seen = ax, ay, True
                    else:
                        if seen:
                            ax, ay = lx, ly
                        elif inflated:
                            ax, ay = infl_ax0[i, p, 0], infl_ax0[i, p, 1]
                        else:
                            ax, ay = real_ax0[i, p, 0], real_ax0[i, p, 1]
                        v = _along(ax, ay, ex, ey, ye, bl, bw, ox, oy, yo, al, aw)
                if inflated:
                    infl[i, p], infl_ax[i, p, 0], infl_ax[i, p, 1] = v, ax, ay
                else:
                    real[i, p], real_ax[i, p, 0], real_ax[i, p, 1] = v, ax, ay
    return real, real_ax, infl, infl_ax


@njit(cache=True)
def nearest_per_polyline(ctr, yaw, hl, hw, points, starts):  # pragma: no cover
    """Per pose group and polyline the smallest signed distance from the ego box (hl, hw) to its points,
    and the first point index (into `points`) that reaches it (ties: the smallest index).

    ctr (G, S, 2) box centres and yaw (G, S): S poses per group, a point's distance being its smallest over
    the group's poses; points (N, 2) stored contiguously per polyline, starts (E + 1,) each polyline's first
    index and N. Returns dist (G, E) [m] and index (G, E).
    """
    G, S = yaw.shape[0], yaw.shape[1]
    E = len(starts) - 1
    dist = np.empty((G, E))
    index = np.empty((G, E), np.int64)
    cs = np.cos(yaw)
    sn = np.sin(yaw)
    for g in range(G):
        for e in range(E):
            best, arg = np.inf, starts[e]
            for n in range(starts[e], starts[e + 1]):
                dn = np.inf
                for s in range(S):
                    c, si = cs[g, s], sn[g, s]
                    qx, qy = points[n, 0] - ctr[g, s, 0], points[n, 1] - ctr[g, s, 1]
                    dx = abs(c * qx + si * qy) - hl
                    dy = abs(-si * qx + c * qy) - hw
                    ox, oy = max(dx, 0.0), max(dy, 0.0)
                    out = np.sqrt(ox * ox + oy * oy)
                    d = max(dx, dy) if out <= 1e-12 else out
                    dn = min(dn, d)
                if dn < best:
                    best, arg = dn, n
            dist[g, e], index[g, e] = best, arg
    return dist, index


@njit(cache=True)
def separation_matrix(t_idx, alpha, a, o, hl, hw, rot, on, heading, r, T):  # pragma: no cover
    """Dense rows A (R, 2T) and bounds l (R,) of the separation rows A z >= l (safety.qp_backend).

    Row i: the pose at fraction alpha[i] of interval t_idx[i] (between p_{t-1}, the origin before the
    first, and p_t), its box centre r ahead along heading[t_idx[i]] (T, 2), turned with it where rot[i]
    (else on fixed t0 axes): a[i] . ((1 - alpha) p_{t-1} + alpha p_t) >= o[i] + h_E(a[i]) - r a[i] . u.
    Rows that are off: zero, bound -inf.
    """
    R = a.shape[0]
    A = np.zeros((R, 2 * T))
    lo = np.empty(R)
    for i in range(R):
        if not on[i]:
            lo[i] = -np.inf
            continue
        t, al = t_idx[i], alpha[i]
        ux, uy = heading[t, 0], heading[t, 1]
        for k in range(2):
            A[i, 2 * t + k] = al * a[i, k]
            if t >= 1:
                A[i, 2 * (t - 1) + k] = (1 - al) * a[i, k]
        if rot[i]:
            yaw = np.arctan2(uy, ux)
            c, s = np.cos(yaw), np.sin(yaw)
        else:
            c, s = 1.0, 0.0
        lo[i] = o[i] + _support(a[i, 0], a[i, 1], c, s, hl[i], hw[i]) - r * (a[i, 0] * ux + a[i, 1] * uy)
    return A, lo


@njit(cache=True)
def direction_matrix(d, tan, on, T):  # pragma: no cover
    """Rows (2D, 2T) over z and bounds (2D,) of the direction cones: slot row i (step i % T) requires the
    segment p_t - p_{t-1} within the cone of half-angle atan(tan[i]) around the unit direction d[i]
    (tan d - m and tan d + m, m the left normal of d, against the segment: >= 0). Off: zero, -inf."""
    D = d.shape[0]
    A = np.zeros((2 * D, 2 * T))
    lo = np.empty(2 * D)
    for i in range(D):
        for side in range(2):
            row = i + side * D
            if not on[i]:
                lo[row] = -np.inf
                continue
            lo[row] = 0.0
            t = i % T
            mx, my = -d[i, 1], d[i, 0]
            if side == 0:
                cx, cy = tan[i] * d[i, 0] - mx, tan[i] * d[i, 1] - my
            else:
                cx, cy = tan[i] * d[i, 0] + mx, tan[i] * d[i, 1] + my
            A[row, 2 * t], A[row, 2 * t + 1] = cx, cy
            if t >= 1:
                A[row, 2 * t - 2], A[row, 2 * t - 1] = -cx, -cy
    return A, lo


@njit(cache=True)
def agent_choice(real, infl, bound, buf):  # pragma: no cover
    """Per agent and pose (A, P) whether the real-footprint row is the tighter one (its slack real - buf
    below the inflated row's infl - bound), and per agent the smallest slack over the poses (A,)."""
    A, P = real.shape
    use_real = np.empty((A, P), np.bool_)
    worst = np.empty(A)
    for i in range(A):
        w = np.inf
        for p in range(P):
            r, f = real[i, p] - buf, infl[i, p] - bound[i, p]
            use_real[i, p] = r < f
            w = min(w, r if r < f else f)
        worst[i] = w
    return use_real, worst


@njit(cache=True)
def agent_slots(order, use_real, real_ax, infl_ax, bound, ctr, yaw, half_l, half_w, buf, hl, hw, ihl, ihw, irot,
                centre, later, a_a, a_o, a_hl, a_hw, a_rot, a_on):  # pragma: no cover
    """Fill the first len(order) agent slots (slot arrays (Ca, P, ...), written in place) with the rows of
    the agents `order`: per pose the tighter box's axis, offset (the agent's support along it plus the
    required clearance), ego half sizes and whether the ego box turns with the heading."""
    P = later.shape[0]
    for k in range(order.shape[0]):
        i = order[k]
        for p in range(P):
            ur = use_real[i, p]
            ax, ay = (real_ax[i, p, 0], real_ax[i, p, 1]) if ur else (infl_ax[i, p, 0], infl_ax[i, p, 1])
            need = buf if ur else bound[i, p] + buf
            ah = _support(ax, ay, np.cos(yaw[i, p]), np.sin(yaw[i, p]), half_l[i], half_w[i])
            if centre and not ur:
                ah = 0.0
            a_a[k, p, 0], a_a[k, p, 1] = ax, ay
            a_o[k, p] = ax * ctr[i, p, 0] + ay * ctr[i, p, 1] + ah + need
            a_hl[k, p], a_hw[k, p] = (hl, hw) if ur else (ihl, ihw)
            a_rot[k, p] = True if ur else irot
            a_on[k, p] = later[p]


@njit(cache=True)
def boundary_slots(rank, best, bound, points, normals, margin, buf, b_a, b_o):  # pragma: no cover
    """Fill the boundary slots (b_a (Cb, G, 2), b_o (Cb, G), in place) of G poses from each pose's
    polylines in `rank` order (G, k): the polyline's nearest point `best` (G, E), its local normal towards
    the ego's t0 side and the offset margin + bound + buf beyond the point along it."""
    G, k = rank.shape
    for g in range(G):
        for j in range(k):
            e = rank[g, j]
            n = best[g, e]
            gx, gy = normals[n, 0], normals[n, 1]
            b_a[j, g, 0], b_a[j, g, 1] = gx, gy
            b_o[j, g] = gx * points[n, 0] + gy * points[n, 1] + (margin + bound[g, e] + buf)


@njit(cache=True)
def solver_poses(plan, u, alpha, r):  # pragma: no cover
    """The solver poses of an iterate: per interval t and fraction alpha (S+1,), the rear axle
    (1 - alpha) p_{t-1} + alpha p_t (as p_{t-1} + alpha (p_t - p_{t-1}), the origin before the first), the
    box centre r ahead of it along the pose's unit heading u (T, 2), and the heading angle. Returns pos
    (T, S+1, 2), ctr (T, S+1, 2), yaw (T, S+1)."""
    T, S = plan.shape[0], alpha.shape[0]
    pos = np.empty((T, S, 2))
    ctr = np.empty((T, S, 2))
    yaw = np.empty((T, S))
    px, py = 0.0, 0.0
    for t in range(T):
        dx, dy = plan[t, 0] - px, plan[t, 1] - py
        ang = np.arctan2(u[t, 1], u[t, 0])
        rx, ry = r * u[t, 0], r * u[t, 1]
        for s in range(S):
            x, y = px + alpha[s] * dx, py + alpha[s] * dy
            pos[t, s, 0], pos[t, s, 1] = x, y
            ctr[t, s, 0], ctr[t, s, 1] = x + rx, y + ry
            yaw[t, s] = ang
        px, py = plan[t, 0], plan[t, 1]
    return pos, ctr, yaw


@njit(cache=True)
def divider_slots(per, arg, cand, tangents, u, reach, allowed_ok, allowed_tan, dir_d, dir_tan,
                  dir_on):  # pragma: no cover
    """Fill the divider slots (dir_d (Cd, T, 2), dir_tan (Cd, T), dir_on (Cd, T), in place) of the T
    intervals from each one's nearest dividers `cand` (T, k): on where the divider's nearest point is
    within `reach` (per (T, E), its point `arg`) and the interval's allowed error leaves a cone
    (`allowed_ok` (T,)); the divider's tangent at that point, turned along the iterate's heading u (T, 2),
    and the tangent of the allowed error `allowed_tan` (T,)."""
    T, k = cand.shape
    for t in range(T):
        for j in range(k):
            e = cand[t, j]
            on = per[t, e] <= reach and allowed_ok[t]
            n = arg[t, e]
            tx, ty = tangents[n, 0], tangents[n, 1]
            if tx * u[t, 0] + ty * u[t, 1] < 0:
                tx, ty = -tx, -ty
            dir_d[j, t, 0], dir_d[j, t, 1] = (tx, ty) if on else (0.0, 0.0)
            dir_tan[j, t] = allowed_tan[t] if on else 0.0
            dir_on[j, t] = on
