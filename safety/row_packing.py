"""Pack only the rows that can bind into a smaller OSQP structure (the solver's active-set pre-filter).

A round's rows A z >= l (dense over the few position columns) mostly cannot bind: slots without an
obstacle (l = -inf), and, inside a trust region |z - c|_inf <= r, every row whose value at the centre
exceeds r * |a|_1 (its smallest value over that box is still >= l). Dropping them leaves the very same
feasible set, so the solution is unchanged, while OSQP's cost per ADMM iteration and its iteration count
fall with the row count. The kept rows go into a structure of a fixed row capacity (ROW_BUCKETS), padded
with zero rows that bound nothing, so each capacity keeps one structure that is only updated.

A soft solve's duals, mapped back to the layout's rows (RowDuals), warm-start the next minimum-violation
round of the same plan: a row keeps its layout index across rounds (its slot, pose and kind), so its
multiplier carries over wherever it is packed next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# row capacities: fine steps, since every padded row is one more slack of the minimum-violation problem
# (OSQP's cost per iteration grows with it); 40 capacities, 8 ... 1024
ROW_BUCKETS = (tuple(range(8, 129, 8)) + tuple(range(144, 257, 16)) + tuple(range(288, 513, 32))
               + tuple(range(576, 1025, 64)))
INACTIVE = -1e30  # at or below this, a lower bound binds nothing (OSQP's infinity)


def row_capacity(count: int) -> int:
    """The smallest cached row capacity that holds `count` rows (multiples of 256 beyond the table)."""
    for b in ROW_BUCKETS:
        if b >= count:
            return b
    return int(256 * np.ceil(count / 256))


def binding_rows(A: np.ndarray, lo: np.ndarray, center: np.ndarray | None, radius: float) -> np.ndarray:
    """(m,) bool: rows of A z >= lo (A (m, n), lo (m,)) that can bind for some z with |z - center|_inf <=
    radius; without a finite radius every row with a finite bound."""
    keep = lo > INACTIVE
    if center is not None and np.isfinite(radius):
        worst = A @ center - radius * np.abs(A).sum(1)  # smallest row value over the box
        keep &= worst <= lo + 1e-9
    return keep


def pack(A: np.ndarray, lo: np.ndarray, price: np.ndarray, keep: np.ndarray, capacity: int
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kept rows first, then zero rows (bound -inf, price 0) up to `capacity`."""
    k = int(keep.sum())
    if k > capacity:
        raise ValueError(f"{k} rows do not fit a capacity of {capacity}")
    A_p = np.zeros((capacity, A.shape[1]))
    A_p[:k] = A[keep]
    lo_p = np.full(capacity, -np.inf)
    lo_p[:k] = lo[keep]
    price_p = np.zeros(capacity)
    price_p[:k] = price[keep]
    return A_p, lo_p, price_p


def pack_flags(flags: np.ndarray, keep: np.ndarray, capacity: int) -> np.ndarray:
    """(capacity,) bool: the kept rows' `flags` (m,) in `pack`'s order, False for the padding."""
    out = np.zeros(capacity, bool)
    out[:int(keep.sum())] = flags[keep]
    return out


@dataclass(frozen=True)
class RowDuals:
    """A soft solve's duals by layout row: `rows` (L,) of each linearised row A z + s >= l, `slacks` (L,) of
    its slack bound s >= 0; zero for rows that were not packed (they did not bind)."""

    rows: np.ndarray
    slacks: np.ndarray

    @classmethod
    def unpack(cls, y: np.ndarray, keep: np.ndarray, m: int) -> RowDuals:
        """From OSQP's duals y (m + capacity,) of a soft structure with m = capacity + n rows before the
        slack bounds, whose first keep.sum() rows are the layout rows `keep` (L,) in order."""
        k = int(keep.sum())
        rows, slacks = np.zeros(len(keep)), np.zeros(len(keep))
        rows[keep] = y[:k]
        slacks[keep] = y[m:m + k]
        return cls(rows, slacks)

    def pack(self, keep: np.ndarray, m: int, ns: int) -> np.ndarray:
        """OSQP's dual warm start (m + ns,) for a soft structure whose first keep.sum() rows are the layout
        rows `keep` (L,); the trust region's and the padding's duals zero."""
        k = int(keep.sum())
        y = np.zeros(m + ns)
        y[:k] = self.rows[keep]
        y[m:m + k] = self.slacks[keep]
        return y
