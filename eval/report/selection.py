"""Which samples a report plots: the learned plan's worst ones, and those a filter changed most.

Worst = highest exact-box collision (ST-P3 convention at 3 s), ties broken by L2 at 3 s; changed most =
largest mean deviation of the first filtered source from its raw plan (samples that count first). Half of `count` each (the rest from
the other list when one runs short), no sample twice, in that order.
"""

from __future__ import annotations

import math
from typing import Any


def _num(row: dict[str, Any], key: str) -> float:
    v = row.get(key, math.nan)
    v = float(v) if isinstance(v, (int, float)) else math.nan
    return v if math.isfinite(v) else -math.inf


def select_samples(
    rows: list[dict[str, Any]], learned: str, filtered: str | None, count: int
) -> list[tuple[str, str]]:
    """[(token, why)] of at most `count` samples; `learned` / `filtered` are source labels."""
    if count <= 0:
        return []
    mine = [r for r in rows if r["source"] == learned]
    worst = sorted(mine, key=lambda r: (_num(r, "col_box_stp3_3s"), _num(r, "l2_stp3_3s")), reverse=True)
    worst_list = [(r["token"], f"worst learned plan (collision {100.0 * _num(r, 'col_box_stp3_3s'):.2f} %, "
                               f"L2 3 s {_num(r, 'l2_stp3_3s'):.2f} m)") for r in worst
                  if _num(r, "l2_stp3_3s") > -math.inf]
    changed_list: list[tuple[str, str]] = []
    if filtered is not None:
        theirs = [r for r in rows if r["source"] == filtered and _num(r, "deviation_mean_m") > 0]
        theirs.sort(key=lambda r: (_num(r, "l2_stp3_3s") > -math.inf, _num(r, "deviation_mean_m")), reverse=True)
        changed_list = [(r["token"], f"changed most by {filtered} (mean deviation "
                                     f"{_num(r, 'deviation_mean_m'):.2f} m)") for r in theirs]
    chosen: dict[str, str] = {}
    want_changed = count // 2 if changed_list else 0
    for tok, why in changed_list:
        if len(chosen) >= want_changed:
            break
        chosen.setdefault(tok, why)
    for tok, why in worst_list + changed_list:
        if len(chosen) >= count:
            break
        chosen.setdefault(tok, why)
    return list(chosen.items())
