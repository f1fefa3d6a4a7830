"""The NLP's rows: the numpy row values that choose them equal CasADi's, and packing keeps every chosen row."""

import numpy as np

from safety import FilterConfig
from safety.linearize import linearize
from safety.nlp_backend import _NLP, FAR_ROW, pack_rows, separation_values
from safety.prepare import prepare
from safety.qp_backend import layout_for
from safety.random_scene import random_scene


def test_packed_rows_are_the_near_rows_at_their_own_poses():
    rng = np.random.default_rng(1)
    cfg = FilterConfig()
    built = {}
    for _ in range(8):
        x = random_scene(rng, int(rng.choice([2, 8])), 20, near_fraction=0.5)
        prep = prepare(x, cfg)
        layout = layout_for(len(x.plan), prep, cfg)
        if not built:  # one CasADi structure to compare against (building one takes a moment)
            built[layout] = _NLP(layout, cfg)
        nlp = built.get(layout)
        plan = x.plan + rng.normal(0.0, 0.5, x.plan.shape)
        rows = linearize(prep, plan, cfg, layout)
        g = separation_values(plan, rows, layout, x.ego.rear_axle_to_center)
        if nlp is not None:  # the same values as the NLP's own rows
            ref = np.asarray(nlp.g_fun(plan.reshape(-1), nlp.params(x.plan, rows, x))).reshape(-1)[:nlp.R]
            assert np.allclose(g, ref, atol=1e-12)
        keep = rows.sep_on & (g <= FAR_ROW)
        packed_rows, packed = pack_rows(rows, keep, layout)
        assert packed.boundary_slots == 0 and packed.horizon == layout.horizon
        assert packed_rows.sep_a.shape[0] == packed.sep_rows and packed_rows.sep_on.sum() == keep.sum()
        t, alpha = layout.row_steps()
        tp, ap = packed.row_steps()
        on = packed_rows.sep_on
        src = sorted(zip(t[keep], alpha[keep], rows.sep_o[keep], rows.sep_a[keep, 0], strict=True))
        dst = sorted(zip(tp[on], ap[on], packed_rows.sep_o[on], packed_rows.sep_a[on, 0], strict=True))
        assert src == dst  # every near row, at its own step and sub-step, nothing else
        per_pose = keep.reshape(layout.agent_slots + layout.boundary_slots, -1).sum(0).max()
        assert per_pose <= packed.agent_slots <= max(layout.agent_slots + layout.boundary_slots, 1)
    assert built
