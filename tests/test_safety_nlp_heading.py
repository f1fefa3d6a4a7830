"""The NLP's exact heading cannot be cancelled: u_t = (dp_t + DELTA u_ref) / |...| vanishes where a step
goes DELTA back along the reference heading, which shrinks the rotated footprint to a point and frees every
separation row. IPOPT found that point and stalled there; hard rows dp_t . u_ref >= -HEADING_FLOOR DELTA
keep it out."""

import numpy as np

import safety.nlp_backend as nlp_backend
from safety import FilterConfig
from safety.prepare import prepare
from safety.random_scene import random_scene
from safety.tracks import agent_tracks


def _scene(index: int, agents: int = 8):
    rng = np.random.default_rng(7 + 1000 * agents + 20)  # the A/B scenes of the docs (8 agents, 20 map elements)
    for i in range(index + 1):
        inp = random_scene(rng, agents, 20, token=f"a{agents}_{i}", near_fraction=0.15)
    return inp


def _shortest_heading(inp, cfg, monkeypatch) -> float:
    """The shortest |dp_t + DELTA u_ref,t| over the IPOPT solutions of one NLP solve of `inp` [m]."""
    found = []
    build = nlp_backend._NLP.__init__

    def recording(problem, layout, cfg_):  # each structure's solver, wrapped as it is built
        build(problem, layout, cfg_)
        solver, T = problem.solver, problem.T

        def record(**kw):
            res = solver(**kw)
            z = np.asarray(res["x"]).reshape(-1)[:2 * T].reshape(T, 2)
            u_ref = np.asarray(kw["p"]).reshape(-1)[-4 - 2 * T:-4].reshape(2, T).T  # see _NLP.params
            dp = z - np.vstack([np.zeros((1, 2)), z[:-1]])
            found.append(float(np.linalg.norm(dp + nlp_backend.DELTA * u_ref, axis=1).min()))
            return res

        record.stats = solver.stats
        problem.solver = record

    monkeypatch.setattr(nlp_backend._NLP, "__init__", recording)
    nlp_backend.NLPBackend(cfg).solve(prepare(inp, cfg, agent_tracks(inp, cfg)), cfg)
    assert found, "IPOPT was never called"
    return min(found)


def test_the_heading_floor_keeps_ipopt_from_cancelling_the_heading(monkeypatch):
    """Scene a8_32: without the hard rows IPOPT ends with a step DELTA back along its reference heading
    (|dp + DELTA u_ref| ~ 0, the footprint a point); with them the heading stays at least (1 - HEADING_FLOOR)
    DELTA long."""
    cfg = FilterConfig(backend="nlp")
    inp = _scene(32)
    floor = (1 - nlp_backend.HEADING_FLOOR) * nlp_backend.DELTA
    assert _shortest_heading(inp, cfg, monkeypatch) >= floor - 1e-6
    monkeypatch.setattr(nlp_backend, "HEADING_FLOOR", 1e9)  # the rows bound nothing
    assert _shortest_heading(inp, cfg, monkeypatch) < 0.1 * floor
