"""The report's plots: the collision-rate chart and one figure per chosen sample (eval.report.selection).

Sample figures show the main model's raw plan with every filtered plan made from it; each caption says why
the sample was chosen and the sample's scores per source.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from eval.report.scoring import KIND_FILTERED, PlanSource
from eval.report.selection import select_samples


def _score_text(row: dict[str, Any]) -> str:
    def num(key: str, scale: float = 1.0) -> str:
        v = row.get(key)
        return f"{scale * v:.2f}" if isinstance(v, float) and math.isfinite(v) else "n/a"

    status = f", {row['status']}" if row.get("status") else ""
    if num("l2_stp3_3s") == "n/a":
        return f"{row['source']}: {row.get('note') or 'not counted'}{status}"
    # collision in percent, as the tables show it (the row holds the fraction of steps)
    return f"{row['source']}: L2 3 s {num('l2_stp3_3s')} m, collision {num('col_box_stp3_3s', 100.0)} %{status}"


def _slug(token: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in token)[:40]


def write_plots(
    plot_dir: Path, rows: list[dict[str, Any]], summary: dict[str, Any], sources: list[PlanSource], store: Any,
    count: int, progress: bool = True,
) -> list[Path]:
    """Write the plots into `plot_dir`; returns their paths (collision chart first)."""
    from tqdm import tqdm

    from eval.plots.collision_bars import plot_collision_bars
    from eval.plots.sample_figure import plot_sample

    for stale in plot_dir.glob("sample_*.png"):  # an earlier report's samples, so the folder matches report.md
        stale.unlink()
    main = sources[0]
    mine = [s for s in sources if s.kind == KIND_FILTERED and s.variant == main.variant]
    chosen = select_samples(rows, main.label, mine[0].label if mine else None, count)
    by_token: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_token.setdefault(r["token"], []).append(r)
    # the bar counts every plot (the chart too) and ends with its line, so what is printed next starts a line
    with tqdm(total=len(chosen) + 1, desc="plots", unit="plot", disable=not progress) as bar:
        paths = [plot_collision_bars(plot_dir / "collision_rates.png", summary["planning"])]
        bar.update()
        for k, (token, why) in enumerate(chosen, start=1):
            record = store.load(token)
            filtered = {s.label: s.filtered.plans[token].trajectory[:, :2] for s in mine if token in s.filtered.plans}
            caption = why + "\n" + "\n".join(_score_text(r) for r in by_token.get(token, []) if r["kind"] != "expert")
            paths.append(plot_sample(plot_dir / f"sample_{k:02d}_{_slug(token)}.png", store, record,
                                     main.preds.lines.get(token), main.preds.plans.get(token), filtered, caption,
                                     raw_label=f"raw plan: {main.label}"))
            bar.update()
    return paths
