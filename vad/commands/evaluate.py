"""`vad eval`: score learned, filtered, oracle-filtered and expert plans on the same samples; tables and plots.

    vad eval --preds PREDS [--preds LABEL=PREDS2 ...] [--filtered [LABEL=]FILTERED[@VARIANT] ...] --data RECORDS --out DIR
    vad eval --preds PREDS --data RECORDS --write-oracle-scenes ORACLE.jsonl    (then `vad filter --scenes`)

PREDS: `vad predict` files (the first is the main model, e.g. `ego_status=...`, the others its variants,
e.g. `no_ego_status=...`); FILTERED: `vad filter` outputs, labelled "filtered (<backend>)" by default (label
the oracle ones, e.g. "oracle scene + filter (qp)=ORACLE_QP.jsonl"). Writes DIR/rows.csv, summary.json,
report.md and plots/; prints the main table. Settings: the `[eval]` section (`--set eval.num_plots=4`).
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preds", action="append", required=True, metavar="[LABEL=]PREDS",
                   help="predictions file of `vad predict` (repeatable; the first is the main model)")
    p.add_argument("--filtered", action="append", default=[], metavar="[LABEL=]FILTERED[@VARIANT]",
                   help="output of `vad filter` (repeatable); @VARIANT: the --preds label whose plans it filtered")
    p.add_argument("--data", required=True, metavar="RECORDS", help="records folder with the GT")
    p.add_argument("--out", metavar="DIR", help="report folder")
    p.add_argument("--dataroot", default=None, help="where the records' images are, if the dataset moved")
    p.add_argument("--write-oracle-scenes", metavar="ORACLE.jsonl", default=None,
                   help="write the oracle scene file of the first --preds (GT scene, learned plan) and stop")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--no-detection", action="store_true", help="skip the devkit's detection mAP / NDS")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from eval.oracle import write_oracle_scenes
    from eval.report import SourceError, parse_spec, run_eval
    from vad.config import resolve_config
    from vad.data.record import RecordFormatError
    from vad.output_paths import input_problem, output_problem

    if args.write_oracle_scenes:  # checked before the work
        problem = output_problem("--write-oracle-scenes", args.write_oracle_scenes) or input_problem(
            "--write-oracle-scenes", args.write_oracle_scenes, {"--preds": parse_spec(args.preds[0]).path})
    else:
        problem = output_problem("--out", args.out, folder=True) if args.out else None
    if problem:
        print(f"vad eval: {problem}", file=sys.stderr)
        return 2
    try:
        if args.write_oracle_scenes:
            spec = parse_spec(args.preds[0])
            n = write_oracle_scenes(spec.path, args.data, args.write_oracle_scenes)
            print(f"vad eval: {n} oracle scenes -> {args.write_oracle_scenes} "
                  f"(next: vad filter --scenes {args.write_oracle_scenes} --out ORACLE_FILTERED.jsonl)")
            return 0
        if not args.out:
            print("vad eval: --out DIR is required (unless --write-oracle-scenes)", file=sys.stderr)
            return 2
        cfg = resolve_config(args.config, args.set).eval
        report = run_eval([parse_spec(s) for s in args.preds], [parse_spec(s) for s in args.filtered], args.data,
                          args.out, cfg, dataroot=args.dataroot, plots=not args.no_plots,
                          detection=not args.no_detection, progress=not args.quiet)
    except (SourceError, RecordFormatError, FileNotFoundError, ValueError) as e:
        print(f"vad eval: {e}", file=sys.stderr)
        return 1
    print(report.main_table)
    for w in report.summary["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(f"\nvad eval: {len(report.rows)} rows, report in {report.out_dir}/report.md "
          f"({len(report.plots)} plots)")
    return 0
