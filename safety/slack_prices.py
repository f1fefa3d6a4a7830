"""The minimum-violation (soft) problem's row prices and iteration budget, shared by both OSQP problems
(the 2-D SQP of safety.qp_backend and the re-timing along the raw path of safety.path_speed).

Every linearised row of a soft problem gets a slack priced linearly: safety rows (separation, direction)
at `slack_weight`, kinematic rows KINEMATIC_PRICE times more, so a minimum-violation plan gives up
clearance before drivability. A kinematic row that holds at the round's centre keeps its slack pinned at
0 (`pinned_slacks`): the round may not break a limit the iterate meets, and the centre, with the safety
rows' slacks, stays a feasible point. On 90 captured minimum-violation QPs the optimum is the same to
ADMM's accuracy (the six largest gaps, solved again to 1e-7: costs equal to 3-5 digits), and ADMM needs a third fewer
iterations (403 -> 273 in the median). A pinned slack keeps its price: it no longer moves the solution,
but it sets OSQP's cost scaling, and lower prices there cost iterations (docs/safety_filter_latency.md).
"""

from __future__ import annotations

import numpy as np

from safety.linearize import Layout
from safety.row_packing import INACTIVE

KINEMATIC_PRICE = 100.0  # kinematic slack price relative to the safety rows'
SOFT_ITER_FACTOR = 5  # the soft problem gets this many times osqp_max_iter (unfinished = still a candidate)


def slack_prices(layout: Layout, cfg) -> np.ndarray:
    """(layout.linear_rows,) slack price per linearised row of the layout, in its row order."""
    price = np.full(layout.linear_rows, cfg.slack_weight)
    price[layout.safety_rows:] *= KINEMATIC_PRICE
    return price


def pinned_slacks(layout: Layout, A: np.ndarray, lo: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(layout.linear_rows,) bool: the kinematic rows of A x >= lo (A (L, n), lo (L,)) that hold at `center`
    (n,), whose slack a soft solve pins at 0 (rows at or below OSQP's infinity bind nothing and are never
    pinned)."""
    pinned = np.zeros(layout.linear_rows, bool)
    k = layout.safety_rows
    pinned[k:] = (A[k:] @ center >= lo[k:]) & (lo[k:] > INACTIVE)
    return pinned
