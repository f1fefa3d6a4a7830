"""The files of `vad bench real`: summary (JSON), table (markdown), per-plan rows (CSV), worst-case plots.

The table is `vad eval`'s main table (eval.report.table.main_columns) plus the real drivable-area column
`offroad` and the filter's status counts, so the numbers read the same way as the synthetic ones.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from eval.report.files import write_json, write_rows_csv, write_text
from eval.report.summary import ROW_FIELDS, summarise
from eval.report.table import Column, main_columns, markdown_table

OFFROAD_COLUMN = Column("off drivable area 1/2/3 s [%]", tuple(f"offroad_stp3_{t}s" for t in (1, 2, 3)), "%")


def expert_check(rows: list[dict[str, Any]], gt_ok: dict[str, bool], labels: list[str]) -> dict[str, Any]:
    """The GT-as-plan check: its L2 and, per filtered label, how often it came back `unchanged`.

    `gt_ok[token]`: the expert plan passes the verifier in its GT scene. Every such keyframe must come back
    `unchanged` (`unchanged_where_ok` = 1.0); the others are the keyframes where real driving itself breaks
    a constraint as configured (e.g. a 3 m front gap in queues, 1 m to a boundary at kerbs).
    """
    out: dict[str, Any] = {"keyframes": len(gt_ok), "gt_satisfies_constraints": sum(gt_ok.values())}
    raw = [r for r in rows if r["source"] == "expert"]
    l2 = [float(r["l2_uniad_3s"]) for r in raw if r.get("l2_uniad_3s") == r.get("l2_uniad_3s")]
    out["expert_l2_max_m"] = max(l2) if l2 else None
    for lab in labels:
        mine = [r for r in rows if r["source"] == lab]
        ok = [r for r in mine if gt_ok.get(r["token"], False)]
        out[lab] = {
            "filtered": len(mine),
            "unchanged": sum(r["status"] == "unchanged" for r in mine),
            "gt_ok": len(ok),
            "unchanged_where_ok": (sum(r["status"] == "unchanged" for r in ok) / len(ok)) if ok else None,
        }
    return out


def write_report(
    out_dir: str | os.PathLike,
    rows: list[dict[str, Any]],
    order: list[tuple[str, str]],
    meta: dict[str, Any],
    check: dict[str, Any],
) -> dict[str, Path]:
    out = Path(out_dir)
    summaries = summarise(rows, order)
    columns = main_columns("stp3")
    columns.insert(len(columns) - 3, OFFROAD_COLUMN)
    table = markdown_table(summaries, columns)
    status_lines = [f"- {lab}: " + ", ".join(f"{k} {v}" for k, v in sorted(s.get("status_counts", {}).items()))
                    for lab, s in summaries.items() if "status_counts" in s]
    exp = check
    check_lines = [f"- keyframes: {exp['keyframes']}; the GT trajectory satisfies every constraint (verifier) on "
                   f"{exp['gt_satisfies_constraints']}; GT as plan: max L2 at 3 s = {exp['expert_l2_max_m']} m"]
    for lab, c in exp.items():
        if isinstance(c, dict):
            frac = "n/a" if c["unchanged_where_ok"] is None else f"{100 * c['unchanged_where_ok']:.1f} %"
            check_lines.append(f"- {lab}: unchanged on {c['unchanged']} of {c['filtered']}; "
                               f"on the {c['gt_ok']} keyframes where the GT satisfies the constraints: {frac}")
    md = "\n".join([
        "# The safety filter on the real nuScenes v1.0-mini scenes (GT scene)", "",
        f"Records: `{meta['records']}` ({meta['keyframes']} keyframes of {meta['scenes']} scenes); seed {meta['seed']}; "
        f"NLP on every {meta['nlp_stride']}. keyframe; wall time {meta['wall_s']:.0f} s.",
        "Raw plans: constant velocity / constant turn rate from the ego's history; the expert (GT) trajectory; "
        "the expert with a seeded lateral drift (0.5-2 m at 3 s, either side) and with a seeded speed factor "
        "(0.6-1.4). Filtered against the GT scene: GT agents along their GT futures, the records' dividers and "
        "boundaries. Metrics as `vad eval` (ST-P3 averaging); `off drivable area`: the ego footprint leaves the "
        "real drivable area (nuscenes-maps GeoJSON) by more than 0.05 m^2, on keyframes whose t0 position the "
        "file maps.", "",
        table, "", "## Filter status counts", "", *status_lines, "",
        "## GT trajectory as plan", "", *check_lines, "",
        "## Worst cases", "", *[f"![{p.name}]({p.name})" for p in meta.get("plots", [])], "",
    ])
    paths = {
        "summary": write_json(out / "summary.json", {"meta": {k: (str(v) if isinstance(v, Path) else v)
                                                              for k, v in meta.items() if k != "plots"},
                                                     "plots": [p.name for p in meta.get("plots", [])],
                                                     "summaries": summaries, "expert_check": check}),
        "table": write_text(out / "report.md", md),
        "rows": write_rows_csv(out / "rows.csv", rows, first=ROW_FIELDS),
    }
    return paths
