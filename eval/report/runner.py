"""`run_eval`: score learned, filtered, oracle-filtered and expert plans on the same samples and write the report.

Inputs: predictions files (the first is the main model; others are further model variants, each its own
"learned" row), filtered-plans files of `vad filter` (each its own row; its raw plans are those of the
predictions file they match, see `eval.report.scoring.raw_variant`), and the records folder with the GT.
The samples are those of the main predictions file, in its order. Outputs in `out_dir`:

    rows.csv        one line per sample x plan source (docs/metrics.md, section "Report")
    summary.json    per source aggregates, breakdowns by command / hazard / model variant, perception
    report.md       the tables (ST-P3 / VAD convention first, then UniAD), breakdowns, perception, plots
    plots/          collision_rates.png and one sample_<k>_<token>.png per chosen sample
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eval.config import EvalConfig
from eval.report.perception import PerceptionAccumulator, perception_summary
from eval.report.scoring import (
    EXPERT_LABEL,
    KIND_EXPERT,
    KIND_FILTERED,
    KIND_LEARNED,
    PlanSource,
    raw_variant,
    sample_rows,
)
from eval.report.sources import (
    SourceError,
    SourceSpec,
    read_filtered,
    read_predictions,
    unique_labels,
)
from eval.report.summary import ROW_FIELDS, breakdown, by_command, by_hazard, by_variant, summarise


@dataclass(frozen=True)
class EvalReport:
    out_dir: Path
    rows: list[dict[str, Any]]  # one per sample x plan source
    summary: dict[str, Any]  # what summary.json holds
    markdown: str  # what report.md holds
    main_table: str  # the ST-P3 / VAD convention table (printed by `vad eval`)
    plots: list[Path] = field(default_factory=list)


def _variant_names(specs: list[SourceSpec]) -> list[str]:
    names = [s.label or ("main" if i == 0 else s.path.stem) for i, s in enumerate(specs)]
    return unique_labels(names)


def build_sources(preds_specs: list[SourceSpec], filtered_specs: list[SourceSpec]) -> list[PlanSource]:
    """The plan sources in table order: learned rows, filtered rows (as given), the expert."""
    if not preds_specs:
        raise SourceError("at least one predictions file (--preds) is needed")
    variants = _variant_names(preds_specs)
    preds = []
    for i, (spec, variant) in enumerate(zip(preds_specs, variants, strict=False)):
        label = spec.label or ("learned" if i == 0 else f"learned ({variant})")
        preds.append(read_predictions(spec, label))
    filt = [read_filtered(s) for s in filtered_specs]
    for spec in filtered_specs:
        if spec.variant is not None and spec.variant not in variants:
            valid = ", ".join(repr(v) if v == p.label else f"{v!r} (the --preds file of the row {p.label!r})"
                              for v, p in zip(variants, preds, strict=True))
            raise SourceError(f"{spec.path}: variant {spec.variant!r} after '@' is no predictions label; "
                              f"valid: {valid}")
    labels = unique_labels([p.label for p in preds] + [f.label for f in filt] + [EXPERT_LABEL])
    sources = []
    for p, variant, lab in zip(preds, variants, labels, strict=False):
        sources.append(PlanSource(lab, KIND_LEARNED, variant, preds=dataclasses.replace(p, label=lab)))
    for f, spec, lab in zip(filt, filtered_specs, labels[len(preds):], strict=False):
        raw = preds[variants.index(spec.variant)] if spec.variant is not None else raw_variant(f, preds)
        sources.append(PlanSource(lab, KIND_FILTERED, variants[preds.index(raw)], preds=raw,
                                  filtered=dataclasses.replace(f, label=lab)))
    sources.append(PlanSource(labels[-1], KIND_EXPERT, ""))
    return sources


def run_eval(
    preds: list[SourceSpec],
    filtered: list[SourceSpec],
    records_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    cfg: EvalConfig = EvalConfig(),
    *,
    dataroot: str | os.PathLike | None = None,
    plots: bool = True,
    detection: bool = True,
    progress: bool = True,
) -> EvalReport:
    """Score every source, write rows.csv, summary.json, report.md and the plots; returns what was written.

    SourceError / RecordFormatError name the file and the field; a sample of the main predictions file
    without a record is an error, samples that another source lacks are counted under "warnings".
    """
    from tqdm import tqdm

    from eval.report.files import write_json, write_rows_csv, write_text
    from eval.report.markdown import report_markdown
    from vad.data.manifest import RecordStore

    out_dir = Path(out_dir)
    store = RecordStore(records_dir, dataroot=dataroot)
    sources = build_sources(preds, filtered)
    main = sources[0].preds
    missing = [t for t in main.tokens if not store.has(t)]
    if missing:
        raise SourceError(f"{main.path}: {len(missing)} tokens have no record in {records_dir}, e.g. {missing[0]!r}")
    for s in sources[1:]:  # a file of other samples would drop out of every table, leaving only a warning
        held = s.preds.lines if s.kind == KIND_LEARNED else (s.filtered.plans if s.kind == KIND_FILTERED else None)
        if held is not None and not any(t in held for t in main.tokens):
            path = s.filtered.path if s.filtered else s.preds.path
            raise SourceError(f"{path}: none of its {len(held)} samples is in the main predictions file {main.path} "
                              f"(e.g. {next(iter(held))!r}); the report scores the main file's samples")
    learned = [s for s in sources if s.kind == KIND_LEARNED]
    acc = {s.label: PerceptionAccumulator.create(cfg) for s in learned}
    rows: list[dict[str, Any]] = []
    for token in tqdm(main.tokens, desc="eval", unit="sample", disable=not progress):
        record = store.load(token)
        rows.extend(sample_rows(record, sources, cfg))
        for s in learned:
            if token in s.preds.lines:
                acc[s.label].add(s.preds, token, record)
    warnings = []
    for s in sources[1:]:
        held = s.preds.lines if s.kind == KIND_LEARNED else (s.filtered.plans if s.kind == KIND_FILTERED else None)
        if held is not None:
            lacking = sum(t not in held for t in main.tokens)
            extra = sum(t not in main.lines for t in held)
            if lacking:
                warnings.append(f"{s.label}: {lacking} samples of the main predictions file are missing")
            if extra:
                warnings.append(f"{s.label}: {extra} samples not in the main predictions file are ignored")
    order = [(s.label, s.kind) for s in sources]
    summary: dict[str, Any] = {
        "samples": len(main.tokens),
        "records": str(Path(records_dir)),
        "sources": {s.label: {"kind": s.kind, "variant": s.variant,
                              "file": str(s.filtered.path if s.filtered else s.preds.path if s.preds else ""),
                              **({"backend": s.filtered.backend} if s.filtered else {}),
                              **({"planner": s.preds.planner} if s.kind == KIND_LEARNED and s.preds.planner else {})}
                    for s in sources},
        "planning": summarise(rows, order),
        "by_command": breakdown(rows, order, by_command),
        "by_hazard": breakdown(rows, order, by_hazard),
        "by_variant": breakdown(rows, order, by_variant),
        "perception": {s.label: perception_summary(s.preds, acc[s.label], store, out_dir, detection)
                       for s in learned},
        "warnings": warnings,
        "config": dataclasses.asdict(cfg),
    }
    plot_paths: list[Path] = []
    if plots:
        from eval.report.figures import write_plots

        plot_paths = write_plots(out_dir / "plots", rows, summary, sources, store, cfg.num_plots, progress)
    summary["plots"] = [str(p.relative_to(out_dir)) for p in plot_paths]
    markdown, main_table = report_markdown(summary, plot_paths, out_dir)
    write_rows_csv(out_dir / "rows.csv", rows, ROW_FIELDS)
    write_json(out_dir / "summary.json", summary)
    write_text(out_dir / "report.md", markdown)
    return EvalReport(out_dir, rows, summary, markdown, main_table, plot_paths)
