"""`vad eval` on a tiny nuScenes-format dataset (v1.0-mini tables, the official mini_train scene): the devkit's
detection mAP / NDS runs from the report, a turning sample is plotted with its camera, and a predictions file
that misses samples of a filtered file is reported under "warnings"."""

from __future__ import annotations

import dataclasses

import data_tiny_nuscenes as tiny
import pytest
from eval_fake_preds import all_tokens, run_filter, write_fake_preds

from eval.config import EvalConfig
from eval.report import SourceSpec, run_eval

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def tiny_report(tmp_path_factory):
    from vad.data.convert import convert_dataset
    from vad.data.manifest import RecordStore

    base = tmp_path_factory.mktemp("tiny_eval")
    root = tiny.write_tiny_dataset(base / "data")
    convert_dataset(root, tiny.VERSION, base / "records", progress=False)
    store = RecordStore(base / "records")
    write_fake_preds(store, base / "preds.jsonl", noise=0.5, seed=0)
    run_filter(base / "preds.jsonl", base / "filtered.jsonl")
    cfg = dataclasses.replace(EvalConfig(), num_plots=1)
    rep = run_eval([SourceSpec(base / "preds.jsonl")], [SourceSpec(base / "filtered.jsonl")], base / "records",
                   base / "report", cfg, progress=False)
    return rep, store


def test_detection_runs_through_the_devkit_on_official_split_tables(tiny_report):
    rep, _ = tiny_report
    per = rep.summary["perception"]["learned"]
    # GT boxes as detections: car and cone found, the out-of-range pedestrian missed (as the metric test)
    assert per["det_map"] == pytest.approx(0.2) and 0.0 < per["det_nds"] <= 1.0
    assert "| learned | 1.000 |" in rep.markdown  # map mAP of GT polylines


def test_turning_samples_are_broken_down_and_plotted(tiny_report):
    rep, store = tiny_report
    assert set(rep.summary["by_command"]) == {"straight", "turning"}
    assert all(r["hazards"] == "none" for r in rep.rows)  # real-format data: no hazard tags
    assert "only the synthetic world writes them" in rep.markdown
    assert len(rep.rows) == 3 * len(all_tokens(store))
    sample = [p for p in rep.plots if p.name.startswith("sample_")]
    assert len(sample) == 1 and sample[0].stat().st_size > 10_000


def test_a_filtered_file_missing_samples_is_a_warning_not_a_silent_gap(tiny_report, tmp_path):
    rep, store = tiny_report
    base = rep.out_dir.parent
    lines = (base / "filtered.jsonl").read_text().splitlines()
    part = tmp_path / "part.jsonl"
    part.write_text("\n".join(lines[:3]) + "\n")
    out = run_eval([SourceSpec(base / "preds.jsonl")], [SourceSpec(part)], base / "records", tmp_path / "r",
                   EvalConfig(), plots=False, detection=False, progress=False)
    n = len(all_tokens(store))
    assert [w for w in out.summary["warnings"] if f"{n - 3} samples" in w and "missing" in w]
    assert sum(r["source"] == "filtered (qp)" for r in out.rows) == 3
    assert out.summary["perception"]["learned"]["na"]["det_map"] == "skipped (--no-detection)"
    assert "## Warnings" in out.markdown


def test_an_invalid_input_line_keeps_its_row_with_a_note_and_leaves_the_means(tiny_report, tmp_path):
    import json

    rep, store = tiny_report
    base = rep.out_dir.parent
    lines = [json.loads(x) for x in (base / "filtered.jsonl").read_text().splitlines()]
    bad_token = lines[0]["token"]
    lines[0].update(status="invalid_input", trajectory=[], intervened=False, message="plan: not numeric")
    path = tmp_path / "with_invalid.jsonl"
    path.write_text("".join(json.dumps(x) + "\n" for x in lines))
    out = run_eval([SourceSpec(base / "preds.jsonl")], [SourceSpec(path)], base / "records", tmp_path / "r",
                   EvalConfig(), plots=False, detection=False, progress=False)
    row = next(r for r in out.rows if r["source"] == "filtered (qp)" and r["token"] == bad_token)
    assert "invalid input" in row["note"] and "not scored" in row["note"] and "l2_stp3_3s" not in row
    s = out.summary["planning"]["filtered (qp)"]
    assert s["n"] == len(all_tokens(store)) and s["status_counts"]["invalid_input"] == 1
    assert s["l2_stp3_1s"] is not None and s["deviation_mean_m"] is not None
