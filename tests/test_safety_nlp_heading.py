"""The NLP's exact heading cannot be cancelled: u_t = (dp_t + DELTA u_ref) / |...| vanishes where a step
goes DELTA back along the reference heading, which shrinks the rotated footprint to a point and frees every
separation row. IPOPT found that point and stalled there; hard rows dp_t . u_ref >= -HEADING_FLOOR DELTA
keep it out."""

import numpy as np

from safety import FilterConfig
from safety.nlp_backend import NLPBackend
from safety.prepare import prepare
from safety.random_scene import random_scene
from safety.tracks import agent_tracks


def _scene(index: int, agents: int = 8):
    rng = np.random.default_rng(7 + 1000 * agents + 20)  # the A/B scenes of the docs (8 agents, 20 map elements)
    for i in range(index + 1):
        inp = random_scene(rng, agents, 20, token=f"a{agents}_{i}", near_fraction=0.15)
    return inp


def test_ipopt_converges_where_it_stalled_on_a_cancelled_heading():
    """Scene a8_32: before the hard rows IPOPT stopped at the 200-iteration limit with a step 0.1 m back
    along its reference heading (|dp + DELTA u_ref| = 0); now it converges."""
    cfg = FilterConfig(backend="nlp")
    inp = _scene(32)
    out = NLPBackend(cfg).solve(prepare(inp, cfg, agent_tracks(inp, cfg)), cfg)
    assert out.converged and "ipopt" not in out.message, out.message

