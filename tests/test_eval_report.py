"""`vad eval` end to end on a tiny synthetic world: fake but valid predictions (GT plan + noise), plans run through
the real safety filter, oracle scenes; the report has every row, finite numbers or explained "n/a", the expert
row scores L2 = 0, the CSV has one line per sample x source, and the plots are written."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from eval_fake_preds import all_tokens, run_filter, write_fake_preds

from eval.config import EvalConfig
from eval.oracle import hold_last_valid, write_oracle_scenes
from eval.report import SourceError, SourceSpec, parse_spec, run_eval
from eval.report.table import main_columns

pytestmark = pytest.mark.slow
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    import torch

    from vad.data.convert import convert_dataset
    from vad.data.manifest import RecordStore
    from vad.synth.config import SynthConfig
    from vad.synth.generate import generate_dataset

    torch.set_num_threads(1)
    base = tmp_path_factory.mktemp("eval")
    cfg = dataclasses.replace(SynthConfig(), scenes=2, scene_seconds=5.0, image_size=(160, 96), seed=5)
    summary = generate_dataset(base / "world", cfg, progress=False)
    convert_dataset(base / "world", summary.version, base / "records", progress=False)
    store = RecordStore(base / "records")
    write_fake_preds(store, base / "preds.jsonl", noise=1.5, seed=0)
    write_fake_preds(store, base / "preds_variant.jsonl", noise=3.0, seed=1)
    run_filter(base / "preds.jsonl", base / "filtered_qp.jsonl")
    run_filter(base / "preds_variant.jsonl", base / "filtered_variant.jsonl")
    write_oracle_scenes(base / "preds.jsonl", base / "records", base / "oracle.jsonl")
    run_filter(base / "oracle.jsonl", base / "oracle_qp.jsonl")
    return base, store


@pytest.fixture(scope="module")
def report(world):
    base, _ = world
    preds = [SourceSpec(base / "preds.jsonl", "ego_status"), SourceSpec(base / "preds_variant.jsonl", "no_ego_status")]
    filtered = [SourceSpec(base / "filtered_qp.jsonl"), parse_spec(f"variant + qp={base / 'filtered_variant.jsonl'}@no_ego_status"),
                SourceSpec(base / "oracle_qp.jsonl", "oracle scene + filter (qp)")]
    cfg = dataclasses.replace(EvalConfig(), num_plots=2)
    return run_eval(preds, filtered, base / "records", base / "report", cfg, progress=False)


LABELS = ["ego_status", "no_ego_status", "filtered (qp)", "variant + qp",
          "oracle scene + filter (qp)", "expert (GT)"]


def test_report_has_every_row_and_only_finite_or_explained_numbers(report):
    planning = report.summary["planning"]
    assert list(planning) == LABELS
    for label, s in planning.items():
        assert s["n_counted"] > 0, label
        for col in main_columns("stp3") + main_columns("uniad"):
            for key in col.keys:
                v = s[key]
                assert (v is None and s["na"][key]) or math.isfinite(v), (label, key, v)
    for label in LABELS:
        assert f"| {label} |" in report.markdown
    assert "nan" not in report.markdown.lower().replace("nanmean", "")
    assert "n/a[" in report.markdown and "not filtered" in report.markdown  # learned rows: no filter numbers
    for label in ("filtered (qp)", "variant + qp", "oracle scene + filter (qp)"):
        s = planning[label]
        assert 0.0 <= s["intervention_rate"] <= 1.0 and s["latency_median_ms"] > 0.0
        assert s["latency_p99_ms"] >= s["latency_median_ms"]
    assert report.main_table in report.markdown
    summary = json.loads((report.out_dir / "summary.json").read_text())  # strict JSON: no NaN
    assert list(summary["planning"]) == LABELS


def test_expert_row_scores_zero_and_filtered_rows_deviate_as_their_files_say(report, world):
    base, _ = world
    expert = report.summary["planning"]["expert (GT)"]
    for t in (1, 2, 3):
        assert expert[f"l2_stp3_{t}s"] == 0.0 and expert[f"l2_uniad_{t}s"] == 0.0
        assert expert[f"col_occ_stp3_{t}s"] == 0.0
    learned = report.summary["planning"]["ego_status"]
    assert learned["l2_stp3_3s"] > 0.1  # the noise shows
    assert report.summary["planning"]["no_ego_status"]["l2_stp3_3s"] > learned["l2_stp3_3s"]
    # deviation of the QP file, recomputed from the files
    raw = {json.loads(x)["token"]: np.array(json.loads(x)["plan"]) for x in open(base / "preds.jsonl")}
    devs = [np.linalg.norm(np.array(d["trajectory"])[:, :2] - raw[d["token"]], axis=1).mean()
            for d in map(json.loads, open(base / "filtered_qp.jsonl"))]
    assert report.summary["planning"]["filtered (qp)"]["deviation_mean_m"] == pytest.approx(np.mean(devs), abs=1e-9)
    assert report.summary["planning"]["ego_status"]["na"]["deviation_mean_m"] == "not filtered"


def test_filtered_files_are_attributed_to_the_variant_they_filtered(report):
    src = report.summary["sources"]
    assert src["filtered (qp)"]["variant"] == "ego_status"
    assert src["variant + qp"]["variant"] == "no_ego_status"
    assert src["filtered (qp)"]["backend"] == "qp"
    by_variant = report.summary["by_variant"]
    assert set(by_variant["no_ego_status"]) == {"no_ego_status", "variant + qp"}


def test_csv_has_one_row_per_sample_and_source(report, world):
    _, store = world
    with open(report.out_dir / "rows.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    tokens = all_tokens(store)
    assert len(rows) == len(tokens) * len(LABELS)
    assert {(r["token"], r["source"]) for r in rows} == {(t, lab) for t in tokens for lab in LABELS}
    hazards = {r["hazards"] for r in rows}
    assert hazards and "none" not in hazards  # every synthetic scene has a hazard
    for r in rows:
        if r["source"] == "expert (GT)" and r["l2_stp3_3s"]:
            assert float(r["l2_stp3_3s"]) == 0.0
        if not r["l2_stp3_3s"]:  # an empty metric cell always says why
            assert r["note"], r
        if r["kind"] == "filtered":
            assert r["status"] in {"unchanged", "solved", "relaxed", "fallback", "invalid_input"}
            assert float(r["solve_ms"]) >= 0.0
    assert set(report.summary["by_hazard"]) == {h for x in hazards for h in x.split(";")}
    assert set(report.summary["by_command"]) <= {"straight", "turning"}


def test_plots_are_written(report):
    names = sorted(p.name for p in report.plots)
    assert "collision_rates.png" in names and sum(n.startswith("sample_") for n in names) == 2
    for p in report.plots:
        assert p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 10_000
        assert f"]({p.relative_to(report.out_dir).as_posix()})" in report.markdown


def test_perception_summary_from_gt_perception_is_perfect_and_detection_explained(report):
    per = report.summary["perception"]["ego_status"]
    assert per["map_map"] == pytest.approx(1.0)
    assert per["motion_minade_car"] == pytest.approx(0.0, abs=1e-3)
    # the synthetic split is not one the devkit's DetectionEval knows: mAP from the records' GT, NDS explained
    assert per["det_map_gt_classes"] == pytest.approx(1.0)
    assert 0.0 < per["det_map"] <= 1.0
    assert per["det_nds"] is None and "v1.0-synth" in per["na"]["det_nds"]


def test_oracle_scenes_hold_the_gt_scene_and_the_learned_plan(world):
    from safety.scene_io import read_scenes

    base, store = world
    preds = [json.loads(x) for x in open(base / "preds.jsonl")]
    lines = [json.loads(x) for x in open(base / "oracle.jsonl")]
    assert [x["token"] for x in lines] == [p["token"] for p in preds]
    for p, o in zip(preds, lines, strict=True):
        r = store.load(o["token"])
        assert o["plan"] == p["plan"] and o["ego"] == p["ego"]
        assert len(o["agents"]) == len(r.boxes) and len(o["map"]) == len(r.map_labels)
        for i, a in enumerate(o["agents"]):
            assert a["score"] == 1.0 and len(a["modes"]) == 1 and a["modes"][0]["prob"] == 1.0
            traj = np.array(a["modes"][0]["traj"])
            m = r.agent_future_mask[i]
            np.testing.assert_allclose(traj[m], r.agent_future[i][m], atol=1e-4)
            if m.any() and not m.all():  # held at the last annotated position
                last = np.flatnonzero(m)[-1]
                np.testing.assert_allclose(traj[last:], np.repeat(traj[last:last + 1], 6 - last, 0), atol=0)
    assert all(line.scene is not None for line in read_scenes(base / "oracle.jsonl"))  # valid scene format


def test_hold_last_valid():
    fut = np.array([[1.0, 0.0], [2.0, 0.0], [9.0, 9.0], [np.nan, np.nan]])
    mask = np.array([True, True, False, True])
    np.testing.assert_array_equal(hold_last_valid(fut, mask, np.zeros(2)), [[1, 0], [2, 0], [2, 0], [2, 0]])
    np.testing.assert_array_equal(hold_last_valid(fut, np.zeros(4, bool), np.array([5.0, 1.0])), [[5, 1]] * 4)


def test_cli_prints_the_table_and_names_bad_files(world, tmp_path, capsys):
    from vad.cli import main

    base, _ = world
    rc = main(["eval", "--preds", str(base / "preds.jsonl"), "--filtered", str(base / "filtered_qp.jsonl"),
               "--data", str(base / "records"), "--out", str(tmp_path / "r"), "--no-plots", "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "| learned |" in out and "| filtered (qp) |" in out and "| expert (GT) |" in out
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"token": "x", "plan": [[0, 0]], "ego": {"speed": 1.0}, "command": 7}\n')
    rc = main(["eval", "--preds", str(bad), "--data", str(base / "records"), "--out", str(tmp_path / "r2")])
    err = capsys.readouterr().err
    assert rc == 1 and f"{bad}:1" in err and "command" in err


def test_cli_scores_a_minimal_line_of_another_planner(world, tmp_path, capsys):
    """docs/predictions_format.md, "Another planner's plans": `token`, `ego.speed` and `plan` are enough."""
    from vad.cli import main

    base, store = world
    mine = tmp_path / "mine.jsonl"
    with open(mine, "w") as f:
        for tok in all_tokens(store):
            r = store.load(tok)
            plan = hold_last_valid(r.ego_future, r.ego_future_mask, np.zeros(2))
            f.write(json.dumps({"token": tok, "ego": {"speed": float(r.ego_status[0])}, "plan": plan.tolist()}) + "\n")
    rc = main(["eval", "--preds", f"my planner={mine}", "--data", str(base / "records"), "--out", str(tmp_path / "r"),
               "--no-plots", "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "| my planner |" in out


def test_cli_refuses_an_out_that_cannot_be_the_folder_before_the_work(world, tmp_path, capsys):
    from vad.cli import main

    base, _ = world
    afile = tmp_path / "afile"
    afile.write_text("")
    args = ["eval", "--preds", str(base / "preds.jsonl"), "--data", str(base / "records"), "--quiet"]
    for extra, said in ((["--out", str(afile)], f"--out {afile}: is a file"),
                        (["--out", str(afile / "r")], f"--out {afile / 'r'}: {afile} is a file, not a folder"),
                        (["--write-oracle-scenes", str(tmp_path)], f"--write-oracle-scenes {tmp_path}: is a folder")):
        assert main([*args, *extra]) == 2, extra
        err = capsys.readouterr().err
        assert err.startswith("vad eval: ") and said in err and len(err.splitlines()) == 1, err
        assert not (afile.parent / "rows.csv").exists()


def test_unknown_variant_names_the_valid_ones_as_the_report_labels_them(world):
    from eval.report.runner import build_sources

    base, _ = world
    preds = [SourceSpec(base / "preds.jsonl"), SourceSpec(base / "preds_variant.jsonl", "no_ego")]
    with pytest.raises(SourceError) as e:
        build_sources(preds, [parse_spec(f"{base / 'filtered_qp.jsonl'}@nosuch")])
    assert "valid: 'main' (the --preds file of the row 'learned'), 'no_ego'" in str(e.value)
    sources = build_sources(preds, [])
    assert [(s.label, s.variant) for s in sources[:2]] == [("learned", "main"), ("no_ego", "no_ego")]


def test_baseline_planners_are_listed_as_baselines(world, tmp_path):
    from eval.baselines import write_baseline_predictions

    base, store = world
    cv = tmp_path / "cv.jsonl"
    write_baseline_predictions(base / "records", next(iter(store.manifest.splits)), "constant_velocity", cv)
    rep = run_eval([SourceSpec(base / "preds.jsonl", "learned"), SourceSpec(cv, "constant velocity")], [],
                   base / "records", tmp_path / "r", plots=False, detection=False, progress=False)
    src = rep.summary["sources"]
    assert src["constant velocity"]["kind"] == "learned" and src["constant velocity"]["planner"] == "constant_velocity"
    assert "planner" not in src["learned"]
    assert "- **constant velocity** (baseline, constant_velocity)" in rep.markdown
    assert "- **learned** (learned)" in rep.markdown


def test_plots_bar_counts_every_plot_and_ends_its_line(report, world, tmp_path, capsys):
    from eval.report.figures import write_plots
    from eval.report.runner import build_sources

    base, store = world
    sources = build_sources([SourceSpec(base / "preds.jsonl", "ego_status")], [SourceSpec(base / "filtered_qp.jsonl")])
    rows = [r for r in report.rows if r["source"] in ("ego_status", "filtered (qp)")]
    paths = write_plots(tmp_path / "plots", rows, report.summary, sources, store, 1, progress=True)
    err = capsys.readouterr().err
    assert len(paths) == 2 and "2/2" in err and err.endswith("\n")


def test_collision_chart_ticks_are_percent(tmp_path, monkeypatch):
    from matplotlib.ticker import PercentFormatter

    import eval.plots.collision_bars as bars

    figs = []
    monkeypatch.setattr(bars, "save_png", lambda fig, path: figs.append(fig) or path)
    bars.plot_collision_bars(tmp_path / "c.png", {"a": {"col_box_stp3_1s": 0.004}})
    (ax,) = figs[0].axes
    assert isinstance(ax.yaxis.get_major_formatter(), PercentFormatter)
    assert ax.get_ylim()[1] == 1.0  # 0.4 % on an axis to 1 %


def test_parse_spec_and_reader_errors(tmp_path):
    from eval.report.sources import read_filtered, read_predictions

    spec = parse_spec("no_ego=/a/b.jsonl")
    assert spec.label == "no_ego" and str(spec.path) == "/a/b.jsonl" and spec.variant is None
    spec = parse_spec("filtered (qp)=/a/b.jsonl@no_ego")
    assert (spec.label, str(spec.path), spec.variant) == ("filtered (qp)", "/a/b.jsonl", "no_ego")
    assert parse_spec("/a/b.jsonl").label is None
    odd = tmp_path / "a=b.jsonl"
    odd.write_text("")
    assert parse_spec(str(odd)).label is None  # an existing file name with "=" stays a file
    with pytest.raises(SourceError, match="no such file"):
        read_predictions(SourceSpec(tmp_path / "missing.jsonl"), "learned")
    bad = tmp_path / "f.jsonl"
    bad.write_text('{"token": "t", "backend": "qp", "status": "solved", "intervened": true, "solve_ms": -1,'
                   ' "trajectory": [[0, 0, 0, 0]]}\n')
    with pytest.raises(SourceError, match=r"f\.jsonl:1: field 'solve_ms'"):
        read_filtered(SourceSpec(bad))


def test_a_predictions_line_that_is_not_json_says_the_column(tmp_path):
    from eval.report.sources import read_predictions

    bad = tmp_path / "p.jsonl"
    bad.write_text('{"token": "t", "plan": [[1, 0]]\n')
    with pytest.raises(SourceError, match=r"p\.jsonl:1: not valid JSON: Expecting ',' delimiter at column 32$"):
        read_predictions(SourceSpec(bad), "learned")
    with pytest.raises(SourceError, match="is a folder, not a file"):
        read_predictions(SourceSpec(tmp_path), "learned")


@pytest.mark.parametrize(
    "content, message",
    [
        (b"[" * 100_000 + b"]" * 100_000 + b"\n", r"p\.jsonl:2: not readable JSON: RecursionError"),
        (b'{"token": ' + b"1" * 5000 + b"}\n", r"p\.jsonl:2: not readable JSON: ValueError: Exceeds the limit"),
        (b'{"token": "\xff"}\n', r"p\.jsonl:2: not UTF-8 text"),
    ],
    ids=["deep-nesting", "long-integer", "not-utf8"],
)
def test_a_line_the_parser_cannot_take_is_a_clear_error(tmp_path, content, message):
    from eval.report.sources import read_predictions

    bad = tmp_path / "p.jsonl"
    bad.write_bytes(b'{"token": "t", "plan": [[1, 0]], "ego": {"speed": 1.0}}\n' + content)
    with pytest.raises(SourceError, match=message):
        read_predictions(SourceSpec(bad), "learned")


@pytest.mark.parametrize("kind", ["preds", "filtered"])
def test_a_file_that_shares_no_sample_with_the_main_one_is_refused(world, tmp_path, capsys, kind):
    """Tokens of another run (another split, renamed samples) would drop the file's row from every table, with
    only a warning and exit 0: one line naming the file instead."""
    from vad.cli import main

    base, _ = world
    src = base / ("preds_variant.jsonl" if kind == "preds" else "filtered_qp.jsonl")
    other = tmp_path / f"other_{kind}.jsonl"
    with open(other, "w") as f:
        for line in map(json.loads, open(src)):
            f.write(json.dumps({**line, "token": "other" + line["token"]}) + "\n")
    rc = main(["eval", "--preds", str(base / "preds.jsonl"), f"--{kind}", str(other), "--data", str(base / "records"),
               "--out", str(tmp_path / "r"), "--no-plots", "--no-detection", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and len(err.splitlines()) == 1, err
    assert err.startswith(f"vad eval: {other}: none of its ") and "main predictions file" in err
    assert not (tmp_path / "r" / "rows.csv").exists()
