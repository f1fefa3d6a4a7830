"""The emergency-braking profile (safety.fallback) is drivable by the verifier's own kinematic limits."""

import numpy as np
import pytest

from safety import FilterConfig, FilterStatus, SafetyFilter
from safety.fallback import _jerk_ok, _plain_speeds, _shortest_jerk_limited_stop, braking_plan
from safety.kinematics import kinematic_violations
from safety.scenarios import one_lane_road, scene, straight_plan

CFG = FilterConfig()


def _violations(plan, v0, a0):
    return kinematic_violations(plan, 0.5, v0, a0, CFG, CFG.tolerance)


def test_braking_is_drivable_from_any_usual_start():
    """500 starts (speed 0-14 m/s, accel -6..3 m/s^2): the profile keeps every limit, the jerk of the step
    that stops and of the release after it included; it is never faster than the ego's speed plus one step
    at the largest starting accel."""
    rng = np.random.default_rng(0)
    for _ in range(500):
        v0, a0 = rng.uniform(0.0, 14.0), rng.uniform(-6.0, 3.0)
        raw = straight_plan(max(v0, 1.0))
        b = braking_plan(raw, 0.5, v0, CFG.fallback_decel, a0, CFG.max_jerk)
        assert _violations(b, v0, a0) == [], (v0, a0)
        speed = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], b]), axis=0), axis=1) / 0.5
        assert speed.max() <= max(v0, 0.0) + 3.0 * 0.5 + 1e-9  # at most a0 <= 3 for one step


def test_the_plain_profile_alone_breaks_the_jerk_limit_where_it_stops():
    """Why the stop is planned: from 2.86 m/s at -4 m/s^2 the plain profile stops in one step (-5.7 m/s^2)
    and then releases to 0, a jerk of 11.4 m/s^3; the planned stop keeps it within 10."""
    v0, a0 = 2.857, -4.009
    raw = straight_plan(v0)
    plain = np.cumsum(_plain_speeds(6, 0.5, v0, 6.0, a0, 10.0) * 0.5)
    plain_plan = np.stack([plain, np.zeros(6)], 1)
    assert any("jerk" in v for v in _violations(plain_plan, v0, a0))
    b = braking_plan(raw, 0.5, v0, 6.0, a0, 10.0)
    assert _violations(b, v0, a0) == []
    assert b[-1, 0] < 0.2  # still a short stop: 0.09 m


def test_no_jerk_limited_stop_falls_back_to_the_plain_profile():
    """Already braking at the limit a few cm/s from standstill: no profile keeps the jerk limit; the plain
    one comes back (no exception)."""
    b = braking_plan(straight_plan(1.0), 0.5, 0.3, 6.0, -6.0, 10.0)
    assert np.allclose(b, 0.0)


@pytest.mark.parametrize("accel", [-4.0, 1.5])
def test_braking_beats_a_colliding_raw_plan_when_the_backend_finds_nothing(accel):
    """A slow ego (2.9 m/s) that is already braking hard, or accelerating, and a constant-speed raw plan
    into a car stopped 7 m ahead: with no candidate from the backend, braking along the raw path (drivable)
    comes back as `fallback`, not the raw plan (the filter ranks drivability first, so an undrivable
    braking profile used to lose to the colliding raw plan)."""

    class Nothing:
        name = "nothing"

        def solve(self, prep, cfg):
            raise RuntimeError("no candidate")

    inp = scene(straight_plan(2.86), 2.86, [([8.0, 0.0, 4.5, 1.9, 0.0], None)], one_lane_road(), "slow",
                accel=accel)
    f = SafetyFilter(FilterConfig(), backend=Nothing())
    r = f.filter(inp)
    assert r.raw_margins.collision < 0  # the raw plan drives into the car
    assert r.status == FilterStatus.FALLBACK, r.message
    assert r.margins.collision >= -CFG.tolerance and r.kinematics_ok


def test_braking_along_a_curve_is_drivable():
    """On a curved raw path the steps' chords are shorter than their arcs, and the verifier measures chords:
    placed by arc length, 98 of these 300 profiles broke the deceleration or jerk limit (-6.001 m/s^2);
    placed by chord, none does, and every step's chord is its planned distance."""
    rng = np.random.default_rng(0)
    for _ in range(300):
        radius, v0, a0 = rng.uniform(8.0, 80.0), rng.uniform(2.0, 16.0), rng.uniform(-3.0, 2.0)
        theta = v0 * 0.5 * np.arange(1, 7) / radius
        raw = np.stack([radius * np.sin(theta), radius * (1 - np.cos(theta))], 1)
        b = braking_plan(raw, 0.5, v0, CFG.fallback_decel, a0, CFG.max_jerk)
        bad = [v for v in _violations(b, v0, a0) if not v.startswith(("curvature", "lateral"))]
        assert bad == [], (radius, v0, a0, bad)
        chords = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], b]), axis=0), axis=1)
        speeds = _plain_speeds(6, 0.5, v0, CFG.fallback_decel, a0, CFG.max_jerk)
        if not _jerk_ok(speeds, 0.5, v0, a0, CFG.max_jerk):
            speeds = _shortest_jerk_limited_stop(6, 0.5, v0, CFG.fallback_decel, a0, CFG.max_jerk)
        assert np.allclose(chords, speeds * 0.5, atol=1e-6)


def _stop_by_linprog(T, dt, speed0, decel, accel0, max_jerk):
    """The shortest jerk-limited stop as the linear programme over the T accelerations, by scipy's HiGHS
    (the reference): min sum_t v_t, v = speed0 + L a >= 0, a >= -decel, |a_t - a_{t-1}| <= max_jerk dt."""
    from scipy.optimize import linprog

    L = np.tril(np.ones((T, T))) * dt
    J = max_jerk * dt
    D = np.eye(T) - np.eye(T, k=-1)
    e0 = np.zeros(T)
    e0[0] = accel0
    res = linprog(L.sum(0), A_ub=np.vstack([-L, D, -D]), b_ub=np.concatenate([np.full(T, speed0), J + e0, J - e0]),
                  bounds=[(-decel, None)] * T, method="highs")
    return None if res.status != 0 else np.maximum(speed0 + L @ res.x, 0.0)


def test_shortest_stop_is_the_linear_programmes_optimum():
    """2,000 random stops (horizons 1-12 steps of 0.1-1 s, speeds 0-25 m/s, accels -10..4 m/s^2, decel 2-9
    m/s^2, jerk 1-25 m/s^3): the closed form finds a profile exactly where HiGHS does, and the same one."""
    rng = np.random.default_rng(1)
    infeasible = 0
    for _ in range(2000):
        T, dt = int(rng.integers(1, 13)), float(rng.choice([0.1, 0.25, 0.5, 1.0]))
        v0 = float(rng.uniform(0.0, 25.0) if rng.random() > 0.1 else rng.uniform(0.0, 0.5))
        args = (T, dt, v0, float(rng.uniform(2.0, 9.0)), float(rng.uniform(-10.0, 4.0)), float(rng.uniform(1.0, 25.0)))
        got, want = _shortest_jerk_limited_stop(*args), _stop_by_linprog(*args)
        assert (got is None) == (want is None), args
        if got is None:
            infeasible += 1
            continue
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9, err_msg=str(args))
        assert _jerk_ok(got, dt, args[2], args[4], args[5])
    assert 100 < infeasible < 1000  # both kinds of start were drawn
