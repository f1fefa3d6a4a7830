"""`vad eval`: the learned-vs-filtered report (per-sample CSV, summary JSON, markdown tables, plots).

    sources     predictions and filtered-plans files, `[LABEL=]FILE`, read and validated
    scoring     one row per sample x plan source (planning metrics, filter status, deviation)
    summary     aggregates per source and breakdowns by command, hazard and model variant
    perception  map mAP, motion metrics and optional devkit detection per predictions file
    table       markdown tables with every "n/a" explained
    markdown    report.md
    selection   which samples are plotted
    figures     the plots of a report (eval.plots draws them)
    files       atomic writes of the CSV, JSON and markdown
    runner      `run_eval`, the whole report
"""

from eval.report.runner import EvalReport, run_eval
from eval.report.sources import SourceError, SourceSpec, parse_spec

__all__ = ["run_eval", "EvalReport", "SourceSpec", "SourceError", "parse_spec"]
