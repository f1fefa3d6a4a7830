"""Markdown tables of a report: one row per plan source; an empty value reads "n/a[k]", its reason below.

`Column` says which summary key a column shows and how (metres, percent, milliseconds). `markdown_table`
renders label -> summary dicts (`eval.report.summary`) and lists the reason for every "n/a" under the
table, so no number is ever silently missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Column:
    header: str
    keys: tuple[str, ...]  # summary keys shown in this cell, joined by " / "
    unit: str = "m"  # "m" (2 decimals), "%" (fraction shown as percent), "ms", "n" (integer), "1" (3 decimals)


def _fmt(value: float, unit: str) -> str:
    if unit == "%":
        return f"{100.0 * value:.2f}"
    if unit == "ms":
        return f"{value:.1f}"
    if unit == "n":
        return f"{int(value)}"
    if unit == "1":
        return f"{value:.3f}"
    return f"{value:.2f}"


def _l2_cols(conv: str) -> list[Column]:
    return [Column(f"L2 {t} s [m]", (f"l2_{conv}_{t}s",)) for t in (1, 2, 3)]


def _cols(prefix: str, conv: str, name: str) -> Column:
    return Column(f"{name} 1/2/3 s [%]", tuple(f"{prefix}_{conv}_{t}s" for t in (1, 2, 3)), "%")


def main_columns(conv: str = "stp3") -> list[Column]:
    """Columns of the main table in one time convention ("stp3" = ST-P3 / VAD average, "uniad" = at t)."""
    return [
        Column("n", ("n_counted",), "n"),
        *_l2_cols(conv),
        _cols("col_box", conv, "collision, exact boxes"),
        _cols("col_occ", conv, "collision, 0.5 m grid"),
        Column("boundary 3 s [%]", (f"bnd_{conv}_3s",), "%"),
        Column("direction 3 s [%]", (f"dir_{conv}_3s",), "%"),
        Column("intervention [%]", ("intervention_rate",), "%"),
        Column("deviation from raw [m]", ("deviation_mean_m",)),
        Column("latency median / p99 [ms]", ("latency_median_ms", "latency_p99_ms"), "ms"),
    ]


def breakdown_columns() -> list[Column]:
    return [
        Column("n", ("n_counted",), "n"),
        Column("L2 3 s [m]", ("l2_stp3_3s",)),
        Column("collision exact 3 s [%]", ("col_box_stp3_3s",), "%"),
        Column("collision grid 3 s [%]", ("col_occ_stp3_3s",), "%"),
        Column("boundary 3 s [%]", ("bnd_stp3_3s",), "%"),
        Column("direction 3 s [%]", ("dir_stp3_3s",), "%"),
        Column("intervention [%]", ("intervention_rate",), "%"),
    ]


def perception_columns() -> list[Column]:
    return [
        Column("map mAP", ("map_map",), "1"),
        Column("AP divider / ped. crossing / boundary", ("map_ap_divider", "map_ap_ped_crossing", "map_ap_boundary"),
               "1"),
        Column("car minADE / minFDE [m]", ("motion_minade_car", "motion_minfde_car")),
        Column("car MR / EPA", ("motion_mr_car", "motion_epa_car"), "1"),
        Column("ped. minADE / minFDE [m]", ("motion_minade_pedestrian", "motion_minfde_pedestrian")),
        Column("ped. MR / EPA", ("motion_mr_pedestrian", "motion_epa_pedestrian"), "1"),
        Column("detection mAP / NDS", ("det_map", "det_nds"), "1"),
        Column("detection mAP, classes with GT", ("det_map_gt_classes",), "1"),
    ]


def markdown_table(summaries: dict[str, dict[str, Any]], columns: list[Column], first: str = "plan source") -> str:
    """A markdown table, one row per label, with the reasons of its "n/a" cells as a numbered list below."""
    reasons: list[str] = []

    def cell(summary: dict[str, Any], col: Column) -> str:
        parts = []
        for k in col.keys:
            v = summary.get(k)
            if v is None:
                why = summary.get("na", {}).get(k, "not computed")
                if why not in reasons:
                    reasons.append(why)
                parts.append(f"n/a[{reasons.index(why) + 1}]")
            else:
                parts.append(_fmt(float(v), col.unit))
        return " / ".join(parts)

    lines = ["| " + " | ".join([first] + [c.header for c in columns]) + " |",
             "|" + "---|" * (len(columns) + 1)]
    for label, summary in summaries.items():
        lines.append("| " + " | ".join([label] + [cell(summary, c) for c in columns]) + " |")
    if reasons:
        lines.append("")
        lines.extend(f"[{i}] {why}" for i, why in enumerate(reasons, start=1))
    return "\n".join(lines)
