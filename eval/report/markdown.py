"""report.md of `vad eval`: the tables of a summary (`eval.report.runner`), with what each column means."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from eval.report.table import breakdown_columns, main_columns, markdown_table, perception_columns

COLUMN_NOTES = """\
Columns: **L2** [m] between the plan and the GT ego trajectory. **collision, exact boxes** (main
collision metric): heading-aware oriented-box overlap of the ego footprint (4.084 m x 1.85 m) with the GT
agents moved along their GT futures (python-fcl, `col_box`). **collision, 0.5 m grid**: the ST-P3 / VAD
occupancy method (`col_occ`: {grid}).
**boundary** / **direction**: the footprint crosses a GT road boundary / the heading differs from a
GT divider within {radius:g} m by more than {heading:g} deg (the filter verifier's rule). **intervention**: share of the filter's lines whose plan it changed.
**deviation from raw**: mean waypoint distance [m] between the filtered and the raw (learned) plan.
**latency**: the filter's wall time per plan [ms], median / 99th percentile. {counting} "expert (GT)" scores
the GT ego trajectory itself: the floor. Definitions: docs/metrics.md."""


def _column_notes(summary: dict[str, Any]) -> str:
    """The notes under the main table, with the eval settings the run used (summary.json `config`)."""
    cfg = summary.get("config", {})
    grid = ("ego box rotated with the plan's heading" if cfg.get("rotate_ego", False)
            else "unrotated ego box")
    grid += (", samples where the GT trajectory itself collides excluded"
             if cfg.get("gt_collision_exclusion", "step") == "sample"
             else ", steps where the GT trajectory itself collides excluded")
    if cfg.get("grid_resolution", 0.5) != 0.5:
        grid += f"; cells of {cfg['grid_resolution']:g} m, not the column's 0.5 m"
    return COLUMN_NOTES.format(grid=grid, radius=cfg.get("divider_radius", 2.0),
                               heading=math.degrees(cfg.get("max_heading_error", math.radians(30.0))),
                               counting=_counting_note(summary))


def _counting_note(summary: dict[str, Any]) -> str:
    """Which samples the columns average: n (the planning columns) is not what the filter columns count."""
    if summary.get("config", {}).get("require_full_future", True):
        n = ("**n**: samples that count for the planning columns: those with a full 3 s GT future "
             "(eval.require_full_future; summary.json `n_counted`).")
    else:
        n = ("**n**: samples that count for the planning columns: those whose GT future reaches 1 s "
             "(eval.require_full_future = false; summary.json `n_counted`); a column at 2 or 3 s averages only "
             "the samples whose GT future reaches it, fewer than n where futures end early.")
    lines = sorted({s["n"] for s in summary["planning"].values() if "status_counts" in s})
    if not lines:
        return n
    count = f"{lines[0]} per filtered source" if len(lines) == 1 else "per source"
    return (f"{n} **intervention**, **deviation** and **latency** count every line of the filtered file for the "
            f"report's samples, whether their GT future counts or not (summary.json `n`: {count}).")


def _kind_text(source: dict[str, Any]) -> str:
    """What a source is, for the list of plan sources: a baseline planner's file (kind "learned" in the
    JSON and CSV, like every predictions file) reads "baseline, <planner>"."""
    if source.get("planner"):
        return f"baseline, {source['planner']}"
    return source["kind"] + (f", {source['backend']}" if "backend" in source else "")


def _breakdown_section(title: str, groups: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    flat = {f"{g}: {label}": s for g, per in groups.items() for label, s in per.items()}
    if not flat:
        return []
    return [f"## {title}", "", markdown_table(flat, breakdown_columns(), "group: plan source"), ""]


def report_markdown(summary: dict[str, Any], plots: list[Path], out_dir: Path) -> tuple[str, str]:
    """(the whole report.md, the main table alone)."""
    planning = summary["planning"]
    main_table = markdown_table(planning, main_columns("stp3"))
    lines = [
        "# Planning report: learned vs filtered plans",
        "",
        f"{summary['samples']} samples of `{summary['records']}`; plan sources:",
        "",
        *[f"- **{label}** ({_kind_text(s)}): `{s['file'] or 'records'}`" for label, s in summary["sources"].items()],
        "",
        "## Main table: ST-P3 / VAD convention (each number at t = mean over the waypoints up to t)",
        "",
        main_table,
        "",
        _column_notes(summary),
        "",
        "## UniAD convention (each number at t = the waypoint at t alone)",
        "",
        markdown_table(planning, main_columns("uniad")),
        "",
    ]
    status = {label: s["status_counts"] for label, s in planning.items() if "status_counts" in s}
    if status:
        lines += ["## Filter status counts", ""]
        lines += [f"- {label}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())) for label, c in status.items()]
        lines += [""]
    lines += _breakdown_section("By command (straight vs turning)", summary["by_command"])
    hazards = summary["by_hazard"]
    if set(hazards) - {"none"}:
        lines += _breakdown_section("By hazard type (scenes of the synthetic world; a sample counts for each of its "
                                    "scene's hazards)", hazards)
    else:
        lines += ["## By hazard type", "", "n/a: the records carry no hazard tags (record.extra['hazards']); "
                  "only the synthetic world writes them.", ""]
    if len(summary["by_variant"]) > 1:
        lines += _breakdown_section("By model variant (each filtered source under the variant whose plans it "
                                    "filtered)", summary["by_variant"])
    lines += ["## Perception (per predictions file)", "",
              markdown_table(summary["perception"], perception_columns(), "predictions"), "",
              "Map AP by Chamfer distance at 0.5 / 1.0 / 1.5 m (MapTR / VAD); motion metrics as VAD defines them; "
              "detection mAP by the nuScenes devkit's DetectionEval on an official split, else from the records' GT with "
              "the devkit's matching and AP (docs/metrics.md).", ""]
    if plots:
        lines += ["## Plots", ""]
        lines += [f"![{p.stem}]({p.relative_to(out_dir).as_posix()})" for p in plots]
        lines += [""]
    if summary.get("warnings"):
        lines += ["## Warnings", ""] + [f"- {w}" for w in summary["warnings"]] + [""]
    return "\n".join(lines), main_table
