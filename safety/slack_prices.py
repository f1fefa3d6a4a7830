"""The minimum-violation (soft) problem's row prices and iteration budget, shared by both OSQP problems
(the 2-D SQP of safety.qp_backend and the re-timing along the raw path of safety.path_speed).

Every linearised row of a soft problem gets a slack priced linearly: safety rows (separation, direction)
at `slack_weight`, kinematic rows KINEMATIC_PRICE times more, so a minimum-violation plan gives up
clearance before drivability.
"""

from __future__ import annotations

import numpy as np

from safety.linearize import Layout

KINEMATIC_PRICE = 100.0  # kinematic slack price relative to the safety rows'
SOFT_ITER_FACTOR = 5  # the soft problem gets this many times osqp_max_iter (unfinished = still a candidate)


def slack_prices(layout: Layout, cfg) -> np.ndarray:
    """(layout.linear_rows,) slack price per linearised row of the layout, in its row order."""
    price = np.full(layout.linear_rows, cfg.slack_weight)
    price[layout.safety_rows:] *= KINEMATIC_PRICE
    return price
