"""The wide re-timing: where the usual re-timing's first minimum-violation solve ends on its trust region
(it cannot reach a stop from speed), the QP offers a re-timing whose first solve may go anywhere along the
raw path, computed only where no other candidate passes and braking along the raw path does."""

import numpy as np

import safety.qp_backend as qp_backend
from safety import FilterConfig, SafetyFilter
from safety.path_speed import retime_along_path
from safety.random_scene import random_scene
from safety.result import FilterStatus


def _scene(index: int, agents: int = 8):
    rng = np.random.default_rng(7 + 1000 * agents + 20)  # the A/B scenes of the docs (8 agents, 20 map elements)
    for i in range(index + 1):
        inp = random_scene(rng, agents, 20, token=f"a{agents}_{i}", near_fraction=0.15)
    return inp


def _on_path(plan: np.ndarray, raw: np.ndarray) -> float:
    """Largest distance [m] of the waypoints from the raw path (origin first, extended straight)."""
    pts = np.vstack([np.zeros((1, 2)), raw, raw[-1] + 30.0 * (raw[-1] - raw[-2]) / np.linalg.norm(raw[-1] - raw[-2])])
    a, b = pts[:-1], pts[1:]
    d = b - a
    t = np.clip(((plan[:, None] - a[None]) * d[None]).sum(-1) / (d * d).sum(-1)[None], 0.0, 1.0)
    return float(np.linalg.norm(plan[:, None] - (a[None] + t[..., None] * d[None]), axis=-1).min(1).max())


def _usual_pass_only(*args, **kwargs):
    return retime_along_path(*args, **kwargs)[0], False  # never "capped": no wide re-timing on demand


def test_the_wide_pass_finds_the_stop_the_usual_one_cannot_reach(monkeypatch):
    # scene a8_28: without the wide pass, braking along the raw path (fallback); a8_13, the first such scene,
    # is solved by the usual re-timing since its later rounds may move 4 m (path_speed.ROUND_RADIUS)
    inp = _scene(28)
    r = SafetyFilter(FilterConfig()).filter(inp)
    assert r.status == FilterStatus.SOLVED
    assert _on_path(r.trajectory[:, :2], np.asarray(inp.plan)) < 1e-6  # a re-timing of the raw path
    monkeypatch.setattr(qp_backend, "retime_along_path", _usual_pass_only)
    assert SafetyFilter(FilterConfig()).filter(inp).status == FilterStatus.FALLBACK


def test_solved_plans_without_it_stay_the_same(monkeypatch):
    """Its plans come last in the verification order: a plan solved without it is solved the same with it."""
    new = [SafetyFilter(FilterConfig()).filter(_scene(i)) for i in range(20)]
    monkeypatch.setattr(qp_backend, "retime_along_path", _usual_pass_only)
    old = [SafetyFilter(FilterConfig()).filter(_scene(i)) for i in range(20)]
    solved = [(a, b) for a, b in zip(old, new, strict=True) if a.status == FilterStatus.SOLVED]
    assert len(solved) >= 5
    assert all(b.status == FilterStatus.SOLVED and np.array_equal(a.trajectory, b.trajectory) for a, b in solved)
