"""The emergency-braking profile along the raw path, jerk-limited so that it stays drivable.

Discretised like the verifier (safety.kinematics): v_t = (distance of step t) / dt with v_0 the ego speed,
a_t = (v_t - v_{t-1}) / dt with a_0 the ego accel, jerk (a_t - a_{t-1}) / dt; the positions follow the raw
path (origin first), each at its step's distance as a chord from the one before, and stop at its end.
First the plain profile a_t = max(a_{t-1} - max_jerk dt, -decel) from a_0 = the ego accel,
v_t = max(v_{t-1} + a_t dt, 0). Where that breaks the jerk limit (the step that stops cuts the deceleration
short, and the release to a = 0 after it can jump by more than max_jerk dt), the shortest stop whose every
jerk holds instead: a linear programme over the T accelerations (scipy's HiGHS), minimising the distance
driven subject to v_t >= 0, a_t >= -decel and |a_t - a_{t-1}| <= max_jerk dt. Where no such profile exists
(an ego already braking harder than the limits allow), the plain one.
"""

from __future__ import annotations

import numpy as np

CHORD_TOL = 1e-9  # [m] a waypoint's chord from the one before matches the step's distance to this
CHORD_ITERATIONS = 8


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
    """(T,) [m/s] speeds of the shortest stop with every jerk (from a_0 = accel0) within max_jerk, or None."""
    from scipy.optimize import linprog  # scipy is a core dependency; imported where used

    L = np.tril(np.ones((T, T))) * dt  # v = speed0 + L a
    J = max_jerk * dt
    D = np.eye(T) - np.eye(T, k=-1)  # (D a)_t = a_t - a_{t-1}; the first row reads a_1 (a_0 moves to the bound)
    e0 = np.zeros(T)
    e0[0] = accel0
    A_ub = np.vstack([-L, D, -D])
    b_ub = np.concatenate([np.full(T, speed0), J + e0, J - e0])
    res = linprog(L.sum(0), A_ub=A_ub, b_ub=b_ub, bounds=[(-decel, None)] * T, method="highs")
    if res.status != 0:
        return None
    return np.maximum(speed0 + L @ res.x, 0.0)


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
    if np.all(np.abs(chord - step) <= CHORD_TOL):
        return out
    # where the path bends within a step the chord is shorter than the arc, and the verifier measures
    # chords: each waypoint moves on along the path until its chord from the one before is the step's
    # distance (a chord grows about as fast as the arc, so a few corrections suffice)
    prev, s_prev = np.zeros(2), 0.0
    for t in range(T):
        s = min(s_prev + step[t], s_path[-1])
        for _ in range(CHORD_ITERATIONS):
            gap = step[t] - np.linalg.norm(at(s) - prev)
            if gap <= CHORD_TOL or s >= s_path[-1]:
                break
            s = min(s + gap, s_path[-1])
        out[t] = at(s)
        prev, s_prev = out[t], s
    return out


def warm_up() -> None:
    """Load the linear-programme solver (the first scipy.optimize import takes ~0.5 s) outside timed plans."""
    _shortest_jerk_limited_stop(2, 0.5, 1.0, 6.0, 0.0, 10.0)
