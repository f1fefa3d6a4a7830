"""The emergency-braking profile along the raw path, jerk-limited so that it stays drivable.

Discretised like the verifier (safety.kinematics): v_t = (distance of step t) / dt with v_0 the ego speed,
a_t = (v_t - v_{t-1}) / dt with a_0 the ego accel, jerk (a_t - a_{t-1}) / dt; the positions follow the raw
path (origin first), each at its step's distance as a chord from the one before, and stop at its end.
First the plain profile a_t = max(a_{t-1} - max_jerk dt, -decel) from a_0 = the ego accel,
v_t = max(v_{t-1} + a_t dt, 0). Where that breaks the jerk limit (the step that stops cuts the deceleration
short, and the release to a = 0 after it can jump by more than max_jerk dt), the shortest stop whose every
jerk holds instead: the linear programme over the T accelerations that minimises the distance driven
subject to v_t >= 0, a_t >= -decel and |a_t - a_{t-1}| <= max_jerk dt, solved exactly in closed form, step
by step (~0.1 ms for 6 steps; scipy's HiGHS took ~3 ms, most of it in its Python layers). Where no such profile exists
(an ego already braking harder than the limits allow), the plain one.
"""

from __future__ import annotations

import math

import numpy as np

CHORD_TOL = 1e-9  # [m] a waypoint's chord from the one before matches the step's distance to this


def _plain_speeds(T: int, dt: float, speed0: float, decel: float, accel0: float, max_jerk: float) -> np.ndarray:
    v, a = speed0, accel0
    out = np.empty(T)
    for t in range(T):
        a = max(a - max_jerk * dt, -decel)
        v = max(v + a * dt, 0.0)
        out[t] = v
    return out


def _jerk_ok(v: np.ndarray, dt: float, speed0: float, accel0: float, max_jerk: float) -> bool:
    acc = np.diff(np.concatenate([[speed0], v])) / dt
    jerk = np.diff(np.concatenate([[accel0], acc])) / dt
    return bool(np.all(np.abs(jerk) <= max_jerk + 1e-9))


def _shortest_jerk_limited_stop(T: int, dt: float, speed0: float, decel: float, accel0: float,
                                max_jerk: float) -> np.ndarray | None:
    """(T,) [m/s] speeds of the shortest stop with every jerk (from a_0 = accel0) within max_jerk, or None
    where no profile keeps v_t >= 0, a_t >= -decel and |a_t - a_{t-1}| <= max_jerk dt (t = 1..T).

    The linear programme min sum_t v_t over those constraints, solved exactly step by step: each step takes
    the lowest acceleration from which the steps left can still keep v >= 0. From (v, a) with R steps left
    the best they can do is release at full jerk, a + k J (J = max_jerk dt, k = 1..R), so v stays >= 0
    exactly where v + dt sum_{k <= m} (a + k J) >= 0 for every m = 0..R: after this step's speed
    v = v_prev + dt a, a >= r_m = -(v_prev / dt + J m (m + 1) / 2) / (m + 1) for every m. The lowest such
    acceleration within [max(a_prev - J, -decel), a_prev + J] gives the lowest speed at every step of every
    feasible profile (an exchange argument: where another profile brakes harder at some step, this one is
    on a bound there and releases at full jerk to v = 0, above which the other stays), hence the
    programme's one optimum; tests/test_safety_fallback.py checks it against scipy's HiGHS."""
    J = max_jerk * dt
    v, a = float(speed0), float(accel0)
    out = np.empty(T)
    for t in range(T):
        m = np.arange(T - t, dtype=np.float64)  # the steps left after this one, 0..R
        need = float(np.max(-(v / dt + J * m * (m + 1.0) / 2.0) / (m + 1.0)))
        lo, hi = max(a - J, -decel), a + J
        a = max(lo, need)
        if a > hi + 1e-12 * max(1.0, abs(hi)):
            return None  # braking harder than the limits allow, or too close to a stop to release in time
        a = min(a, hi)
        v = v + a * dt
        out[t] = v
    return np.maximum(out, 0.0)


def braking_plan(plan: np.ndarray, dt: float, speed0: float, decel: float, accel0: float = 0.0,
                 max_jerk: float = np.inf) -> np.ndarray:
    """(T, 2) [m] rear-axle positions on the raw path, braking from speed0 towards `decel`."""
    plan = np.asarray(plan, np.float64)
    T = len(plan)
    path = np.vstack([np.zeros((1, 2)), plan])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s_path = np.concatenate([[0.0], np.cumsum(seg)])
    if s_path[-1] <= 1e-9:
        return np.zeros((T, 2))
    v = _plain_speeds(T, dt, speed0, decel, accel0, max_jerk)
    if np.isfinite(max_jerk) and not _jerk_ok(v, dt, speed0, accel0, max_jerk):
        limited = _shortest_jerk_limited_stop(T, dt, speed0, decel, accel0, max_jerk)
        v = v if limited is None else limited
    keep = np.concatenate([[True], seg > 1e-9])
    sp_, pp = s_path[keep], path[keep]

    def at(s):
        return np.stack([np.interp(s, sp_, pp[:, 0]), np.interp(s, sp_, pp[:, 1])], -1)

    step = v * dt
    dist = np.minimum(np.cumsum(step), s_path[-1])
    out = at(dist)
    chord = np.linalg.norm(np.diff(np.vstack([np.zeros((1, 2)), out]), axis=0), axis=1)
    if np.all(np.abs(chord - step) <= CHORD_TOL) or not np.all(np.isfinite(step)):
        return out
    # where the path bends within a step the chord is shorter than the arc, and the verifier measures
    # chords: each waypoint goes where the circle of its step's distance around the one before first
    # meets the path ahead
    return _chord_walk(pp, step)


def _chord_walk(path: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(T, 2) [m] points on the polyline `path` (K, 2) from path[0] on, each `steps[t]` [m] in a straight
    line from the one before and ahead of it along the path; at the path's end they stay there."""
    out = np.empty((len(steps), 2))
    pts = path.tolist()
    px, py = pts[0]
    k, lam = 0, 0.0  # the point before: at fraction lam of segment k
    for t, d in enumerate(steps.tolist()):
        if d <= CHORD_TOL or k >= len(pts) - 1:
            out[t] = px, py  # standing, or at the path's end
            continue
        (ax, ay), (bx, by) = pts[k], pts[k + 1]
        length = math.hypot(bx - ax, by - ay)
        if lam + d / length <= 1.0:  # still on the segment of the point before: a straight step
            lam += d / length
            px, py = ax + lam * (bx - ax), ay + lam * (by - ay)
        else:
            # on a later segment, whose start lies within d of the point before: the distance from it
            # grows past d at the larger root of |A + mu (B - A) - p|^2 = d^2
            k, lam = k + 1, 0.0
            while k < len(pts) - 1:
                (ax, ay), (bx, by) = pts[k], pts[k + 1]
                ex, ey, fx, fy = bx - ax, by - ay, ax - px, ay - py
                qa, qb, qc = ex * ex + ey * ey, 2.0 * (ex * fx + ey * fy), fx * fx + fy * fy - d * d
                mu = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
                if mu <= 1.0:
                    lam = max(mu, 0.0)
                    px, py = ax + lam * ex, ay + lam * ey
                    break
                k += 1
            else:
                px, py = pts[-1]
        out[t] = px, py
    return out
