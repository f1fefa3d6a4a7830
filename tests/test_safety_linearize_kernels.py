"""The compiled loops of the linearisation equal the numpy separation geometry and bookkeeping they replace."""

import numpy as np

from safety.linearize import fractions, iterate_headings
from safety.linearize_kernels import agent_separation, divider_slots, nearest_per_polyline, solver_poses
from safety.separation import box_separation, point_separation


def _boxes(rng, A, P):
    ego_ctr = rng.uniform(-6.0, 6.0, (P, 2))
    ego_yaw = rng.uniform(-np.pi, np.pi, P)
    ctr = rng.uniform(-8.0, 8.0, (A, P, 2))
    yaw = rng.uniform(-np.pi, np.pi, (A, P))
    half = rng.uniform(0.5, 3.0, (A, 2))
    return ego_ctr, ego_yaw, ctr, yaw, half


def test_separating_axis_values_and_axes_equal_numpy():
    rng = np.random.default_rng(0)
    A, P = 40, 15
    ego_ctr, ego_yaw, ctr, yaw, half = _boxes(rng, A, P)
    hl, hw, ihl, ihw = 2.0, 0.9, 5.0, 2.4
    unused = np.zeros((A, P, 2))
    real, real_ax, infl, infl_ax = agent_separation(ego_ctr, ego_yaw, ctr, yaw, half[:, 0], half[:, 1], hl, hw,
                                                    ihl, ihw, False, unused, unused, False)
    e_c, e_y = np.broadcast_to(ego_ctr, ctr.shape), np.broadcast_to(ego_yaw, yaw.shape)
    h_l, h_w = np.broadcast_to(half[:, :1], yaw.shape), np.broadcast_to(half[:, 1:], yaw.shape)
    for (v, ax), size in (((real, real_ax), (hl, hw)), ((infl, infl_ax), (ihl, ihw))):
        ref, ref_ax = box_separation(e_c, e_y, *size, ctr, yaw, h_l, h_w)
        assert np.array_equal(v, ref)
        assert np.array_equal(ax, ref_ax)
    assert (real < 0).any() and (real > 0).any()  # both overlapping and separated pairs were compared
    # the centre rule: fixed t0 axes and a point agent
    _, _, c_v, c_ax = agent_separation(ego_ctr, ego_yaw, ctr, yaw, half[:, 0], half[:, 1], hl, hw, 3.0, 1.5, True,
                                       unused, unused, False)
    zero = np.zeros(yaw.shape)
    ref, ref_ax = box_separation(e_c, zero, 3.0, 1.5, ctr, zero, 0.0 * h_l, 0.0 * h_w)
    assert np.array_equal(c_v, ref) and np.array_equal(c_ax, ref_ax)


def test_consistent_axes_hold_the_last_separated_side():
    # the ego drives straight through a stopped car: the poses overlapping it and the one clear ahead of it
    # keep the axis of the last pose behind it, so the rows ask for "behind", not "ahead"
    P = 9
    ego_ctr = np.stack([np.linspace(-12.0, 12.0, P), np.zeros(P)], 1)
    ego_yaw = np.zeros(P)
    ctr = np.zeros((1, P, 2))
    yaw = np.zeros((1, P))
    half = np.array([[2.0, 1.0]])
    own = agent_separation(ego_ctr, ego_yaw, ctr, yaw, half[:, 0], half[:, 1], 2.0, 1.0, 2.0, 1.0, False,
                           np.zeros((1, P, 2)), np.zeros((1, P, 2)), False)
    real, real_ax = agent_separation(ego_ctr, ego_yaw, ctr, yaw, half[:, 0], half[:, 1], 2.0, 1.0, 2.0, 1.0,
                                     False, own[1], own[3], True)[:2]
    assert (own[0][0, :3] > 0).all() and (own[0][0, 3:6] < 0).all() and own[1][0, -1, 0] == 1.0
    assert np.array_equal(real_ax[0], np.tile([-1.0, 0.0], (P, 1)))  # behind the car at every pose
    # the separation along the held axis: the gap behind the car, negative once past its rear
    assert np.allclose(real[0], -ego_ctr[:, 0] - 4.0)
    # before any separated pose, the t0 axis is used
    start = np.zeros((1, P, 2))
    start[..., 1] = 1.0
    _, ax = agent_separation(np.zeros((P, 2)), ego_yaw, ctr, yaw, half[:, 0], half[:, 1], 2.0, 1.0, 2.0, 1.0,
                             False, start, start, True)[:2]
    assert np.array_equal(ax[0], start[0])


def test_nearest_point_per_polyline_equals_brute_force():
    rng = np.random.default_rng(1)
    G, S = 6, 3
    ctr = rng.uniform(-5.0, 5.0, (G, S, 2))
    yaw = rng.uniform(-np.pi, np.pi, (G, S))
    counts = rng.integers(1, 30, 7)
    points = rng.uniform(-10.0, 10.0, (int(counts.sum()), 2))
    points[5] = points[4]  # a tie: the first index wins
    starts = np.append(0, np.cumsum(counts)).astype(np.int64)
    dist, index = nearest_per_polyline(ctr, yaw, 2.0, 0.9, points, starts)
    d = point_separation(ctr[:, :, None], yaw[:, :, None], 2.0, 0.9, points[None, None])[0].min(1)  # (G, N)
    for e in range(len(counts)):
        part = d[:, starts[e]:starts[e + 1]]
        assert np.array_equal(dist[:, e], part.min(1))
        assert np.array_equal(index[:, e], starts[e] + part.argmin(1))


def test_separation_rows_read_the_pose_between_two_waypoints():
    from safety.linearize_kernels import separation_matrix
    from safety.separation import half_extent

    rng = np.random.default_rng(2)
    T, R, r = 4, 30, 1.3
    z = rng.uniform(-5.0, 5.0, 2 * T)
    p = z.reshape(T, 2)
    heading = rng.normal(size=(T, 2))
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    t_idx = rng.integers(0, T, R)
    alpha = rng.choice([0.0, 0.5, 1.0], R)
    a = rng.normal(size=(R, 2))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    o, hl, hw = rng.normal(size=R), rng.uniform(1, 3, R), rng.uniform(0.5, 1.5, R)
    rot, on = rng.random(R) < 0.5, rng.random(R) < 0.8
    A, lo = separation_matrix(t_idx, alpha, a, o, hl, hw, rot, on, heading, r, T)
    prev = np.where(t_idx[:, None] >= 1, p[np.maximum(t_idx - 1, 0)], 0.0)
    pos = (1 - alpha[:, None]) * prev + alpha[:, None] * p[t_idx]
    u = heading[t_idx]
    yaw = np.where(rot, np.arctan2(u[:, 1], u[:, 0]), 0.0)
    g = (a * (pos + r * u)).sum(1) - half_extent(a, yaw, hl, hw) - o  # the row's value at z
    assert np.allclose((A @ z - lo)[on], g[on], atol=1e-12)
    assert (lo[~on] == -np.inf).all() and not A[~on].any()


def test_direction_rows_hold_exactly_inside_the_cone():
    from safety.linearize_kernels import direction_matrix

    T = 3
    d = np.array([[1.0, 0.0], [0.0, 1.0], [np.sqrt(0.5), np.sqrt(0.5)]])  # slot 0: one divider, steps 0..2
    tan = np.full(3, np.tan(np.radians(30.0)))
    A, lo = direction_matrix(d, tan, np.ones(3, bool), T)
    for step, axis in enumerate(d):
        for deg, inside in ((0.0, True), (29.0, True), (-29.0, True), (31.0, False), (-31.0, False)):
            ang = np.arctan2(axis[1], axis[0]) + np.radians(deg)
            seg = np.zeros((T, 2))
            seg[step] = [np.cos(ang), np.sin(ang)]
            z = np.cumsum(seg, 0).reshape(-1)  # positions whose only motion is in this step
            rows = (A @ z - lo)[[step, step + 3]]
            assert (rows >= 0).all() == inside, (step, deg)
    off, lo_off = direction_matrix(d, tan, np.zeros(3, bool), T)
    assert not off.any() and (lo_off == -np.inf).all()


def test_kinematic_rows_are_exact_at_the_iterate():
    from safety import FilterConfig
    from safety.kinematic_rows import kinematic_rows
    from safety.linearize import iterate_headings

    cfg = FilterConfig()
    dt, v0, a0 = 0.5, 6.0, 0.5
    s = np.array([3.2, 6.6, 10.3, 14.0, 17.2, 20.1])  # arc lengths: the speed rises, then falls
    plan = np.stack([s, 0.02 * s**2], 1)  # a gentle left curve
    u = iterate_headings(plan)
    C, lo = kinematic_rows(plan, u, dt, v0, a0, cfg)
    T = len(plan)
    dp = np.diff(np.vstack([[0.0, 0.0], plan]), axis=0).reshape(-1)
    v = np.linalg.norm(dp.reshape(T, 2), axis=1) / dt
    acc = np.diff(np.concatenate([[v0], v])) / dt
    jerk = np.diff(np.concatenate([[a0], acc])) / dt
    row = C @ dp
    assert np.allclose(row[:T], -v)  # speed
    assert np.allclose(row[2 * T:3 * T] - lo[2 * T:3 * T], acc - cfg.min_accel - cfg.solver_buffer)
    assert np.allclose(row[4 * T:5 * T] - lo[4 * T:5 * T], jerk + cfg.max_jerk - cfg.solver_buffer)
    # the heading-change rows are linearised around the iterate: at it, they read phi -/+ dtheta
    theta = np.arctan2(u[:, 1], u[:, 0])
    dtheta = np.diff(np.concatenate([[0.0], theta]))
    curv = (row[6 * T:7 * T] - lo[6 * T:7 * T], row[7 * T:] - lo[7 * T:])
    assert np.allclose(curv[0] + curv[1], 2 * (curv[0] + dtheta))  # phi - dtheta and phi + dtheta
    assert (curv[0] > 0).all() and (curv[1] > 0).all()  # this curve is within the limits
    off = kinematic_rows(plan, u, dt, v0, a0, FilterConfig(kinematics=False))
    assert (off[1] == -np.inf).all() and not off[0].any()


def test_agent_rows_keep_the_tighter_requirement_and_the_closest_agents():
    from safety.linearize_kernels import agent_choice, agent_slots

    real = np.array([[1.0, 0.5], [3.0, 2.0], [0.2, 4.0]])  # (A = 3, P = 2) separations
    infl = np.array([[-1.0, 0.6], [1.0, 1.5], [0.3, -2.0]])
    bound = np.array([[-0.5, -0.5], [0.0, 0.0], [0.0, 0.0]])  # agent 0 is short at t0 (barrier bound)
    buf = 0.04
    use_real, worst = agent_choice(real, infl, bound, buf)
    expect = (real - buf) < (infl - bound)
    assert np.array_equal(use_real, expect)
    assert np.allclose(worst, np.where(expect, real - buf, infl - bound).min(1))
    order = np.argsort(worst)[:2]  # two slots: agents 2 and 0
    assert list(order) == [2, 0]
    rng = np.random.default_rng(3)
    real_ax = rng.normal(size=(3, 2, 2))
    infl_ax = rng.normal(size=(3, 2, 2))
    ctr, yaw = rng.normal(size=(3, 2, 2)), rng.normal(size=(3, 2))
    half_l, half_w = np.array([2.0, 2.5, 1.0]), np.array([1.0, 0.9, 0.5])
    out = [np.zeros((2, 2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2), bool),
           np.zeros((2, 2), bool)]
    agent_slots(order, use_real, real_ax, infl_ax, bound, ctr, yaw, half_l, half_w, buf, 2.0, 0.9, 5.0, 2.4, True,
                False, np.array([True, True]), *out)
    a_a, a_o, a_hl = out[0], out[1], out[2]
    for k, i in enumerate(order):
        for p in range(2):
            ur = use_real[i, p]
            ax = real_ax[i, p] if ur else infl_ax[i, p]
            c, s = np.cos(yaw[i, p]), np.sin(yaw[i, p])
            support = half_l[i] * abs(ax[0] * c + ax[1] * s) + half_w[i] * abs(-ax[0] * s + ax[1] * c)
            assert np.array_equal(a_a[k, p], ax)
            assert np.isclose(a_o[k, p], ax @ ctr[i, p] + support + (buf if ur else bound[i, p] + buf))
            assert a_hl[k, p] == (2.0 if ur else 5.0)


def test_solver_poses_equal_numpy():
    """The iterate's solver poses: the numpy arithmetic they replaced, bit for bit."""
    rng = np.random.default_rng(21)
    for _ in range(200):
        T, S = int(rng.integers(1, 30)), int(rng.integers(1, 5))
        plan = np.cumsum(rng.normal(0.0, 3.0, (T, 2)), 0) * 10.0 ** rng.uniform(-3, 2)
        u = iterate_headings(plan)
        r = float(rng.uniform(0.0, 2.0))
        prev = np.vstack([np.zeros((1, 2)), plan[:-1]])
        alpha = fractions(S)
        pos = prev[:, None] + alpha[None, :, None] * (plan - prev)[:, None]
        ref = (pos, pos + r * u[:, None, :], np.repeat(np.arctan2(u[:, 1], u[:, 0])[:, None], len(alpha), 1))
        for got, want in zip(solver_poses(plan, u, alpha, r), ref, strict=True):
            assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_divider_slots_equal_numpy():
    """The direction slots of each interval's nearest dividers: the numpy they replaced, bit for bit."""
    rng = np.random.default_rng(22)
    for _ in range(200):
        T, E, N, Cd = int(rng.integers(1, 12)), int(rng.integers(1, 6)), 40, int(rng.integers(1, 4))
        per = np.where(rng.random((T, E)) < 0.2, np.inf, rng.uniform(0.0, 4.0, (T, E)))
        arg = rng.integers(0, N, (T, E))
        ang = rng.uniform(-np.pi, np.pi, N)
        tangents = np.stack([np.cos(ang), np.sin(ang)], 1)
        h = rng.uniform(-np.pi, np.pi, T)
        u = np.stack([np.cos(h), np.sin(h)], 1)
        allowed = rng.uniform(-0.2, np.pi / 2 + 0.2, T)
        cand = np.argsort(per, axis=1)[:, :Cd]
        k = cand.shape[1]
        on = (np.take_along_axis(per, cand, 1) <= 2.5) & (allowed < np.pi / 2 - 1e-3)[:, None]
        tan = tangents[np.take_along_axis(arg, cand, 1)]
        tan = np.where(((tan * u[:, None]).sum(-1) < 0)[..., None], -tan, tan)
        want = [np.zeros((Cd, T, 2)), np.zeros((Cd, T)), np.zeros((Cd, T), bool)]
        want[0][:k] = np.where(on[..., None], tan, 0.0).transpose(1, 0, 2)
        want[1][:k] = np.where(on, np.tan(np.maximum(allowed, 0.0))[:, None], 0.0).T
        want[2][:k] = on.T
        got = [np.zeros((Cd, T, 2)), np.zeros((Cd, T)), np.zeros((Cd, T), bool)]
        divider_slots(per, arg, cand, tangents, u, 2.5, allowed < np.pi / 2 - 1e-3, np.tan(np.maximum(allowed, 0.0)),
                      *got)
        for g, w in zip(got, want, strict=True):
            assert g.tobytes() == w.tobytes()


def test_prepared_t0_clearances_are_the_numpy_geometrys():
    """The per-scene t0 values from the compiled passes equal the vectorised numpy geometry, bit for bit:
    each kept agent's separating-axis clearance to the inflated footprint, and the divider heading margin
    from the t0 box's distance to each divider point."""
    from safety import FilterConfig
    from safety.prepare import prepare
    from safety.random_scene import random_scene

    rng = np.random.default_rng(23)
    cfg = FilterConfig()
    checked = 0
    for _ in range(60):
        inp = random_scene(rng, int(rng.integers(0, 24)), int(rng.integers(0, 12)), near_fraction=0.7)
        prep = prepare(inp, cfg)
        ego, tr = inp.ego, prep.tracks
        c0 = np.array([ego.rear_axle_to_center, 0.0])
        if len(tr):
            ref, _ = box_separation(np.broadcast_to(c0, (len(tr), 2)), np.zeros(len(tr)),
                                    ego.length / 2 + cfg.agent_front_margin, ego.width / 2 + cfg.agent_side_margin,
                                    tr.centers[:, 0], tr.yaws[:, 0], tr.sizes[:, 0] / 2, tr.sizes[:, 1] / 2)
            assert prep.h0_inflated.tobytes() == ref.tobytes()
            checked += 1
        dv = prep.dividers
        if dv.count:
            d0, _ = point_separation(c0, np.zeros(1), ego.length / 2, ego.width / 2, dv.points)
            assert dv.d0.tobytes() == d0.tobytes()
            checked += 1
    assert checked > 60
