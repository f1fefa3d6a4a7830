"""`vad demo --quick` end to end (CI's check of the main job): every stage runs through its command, the
report has every plan-source row with finite numbers, and a second run reuses every stage's output."""

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ROWS = ["learned", "learned, no ego status", "constant velocity", "filtered (qp)", "filtered (nlp)",
        "oracle scene + filter (qp)", "oracle scene + filter (nlp)", "expert (GT)"]


@pytest.mark.slow
def test_demo_quick_end_to_end(tmp_path):
    out = tmp_path / "demo"
    cmd = [sys.executable, "-m", "vad.cli", "demo", "--quick", "--out", str(out)]
    first = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1500)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "NOT meaningful" in first.stdout
    summary = json.loads((out / "report" / "summary.json").read_text())
    assert set(ROWS) <= set(summary["planning"]), sorted(summary["planning"])
    for row in ROWS:
        metrics = summary["planning"][row]
        for key in ("l2_stp3_1s", "l2_stp3_2s", "l2_stp3_3s", "col_box_stp3_3s", "col_occ_stp3_3s"):
            assert math.isfinite(metrics[key]), (row, key, metrics[key])
    assert summary["planning"]["expert (GT)"]["l2_stp3_3s"] == 0.0
    report = (out / "report" / "report.md").read_text()
    for row in ROWS:
        assert f"| {row} |" in report, row
    assert list((out / "report" / "plots").glob("*.png"))
    demo = json.loads((out / "demo.json").read_text())
    assert demo["quick"] is True and demo["timings_s"]["total"] > 0

    again = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    for stage in ("world", "records", "train ego_status", "predict ego_status", "filtered (qp)"):
        assert f"[demo] {stage}: reusing" in again.stdout, stage


def test_a_demo_folder_refuses_other_settings(tmp_path, capsys):
    # a folder made by --quick is not reused by a full run, nor by other --set overrides: nothing runs
    from eval.demo import SETTINGS_FILE, DemoError, check_settings, demo_settings
    from eval.demo_config import DemoConfig

    out = tmp_path / "demo"
    quick = demo_settings(DemoConfig(), True, [])
    check_settings(out, quick)
    assert json.loads((out / SETTINGS_FILE).read_text()) == quick
    check_settings(out, quick)  # the same settings: reused
    with pytest.raises(DemoError, match="quick: True there, False now"):
        check_settings(out, demo_settings(DemoConfig(), False, []))
    with pytest.raises(DemoError, match="train.steps=10"):
        check_settings(out, demo_settings(DemoConfig(), True, ["train.steps=10"]))
    with pytest.raises(DemoError, match="quick_steps"):
        check_settings(out, demo_settings(DemoConfig(quick_steps=3), True, []))
    old = tmp_path / "old"  # made before settings were recorded: reused, with a warning
    (old / "records").mkdir(parents=True)
    check_settings(old, quick)
    assert "no demo_settings.json" in capsys.readouterr().out


def test_vad_demo_with_other_settings_stops_before_any_stage(tmp_path, capsys):
    from vad.cli import main

    out = tmp_path / "demo"
    out.mkdir()
    (out / "demo_settings.json").write_text(json.dumps({"quick": True, "demo": {}, "sets": []}))
    assert main(["demo", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "other settings" in err and "quick: True there, False now" in err
    assert sorted(p.name for p in out.iterdir()) == ["demo_settings.json"]


@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
def test_vad_demo_with_an_out_it_cannot_write_is_one_line(tmp_path, capsys, monkeypatch, where):
    from vad.cli import main

    afile = tmp_path / "afile"
    afile.write_text("mine")
    out = {"file": afile, "under_file": afile / "demo", "unwritable": tmp_path / "demo"}[where]
    if where == "unwritable":
        def refuse(self, *args, **kwargs):
            raise PermissionError(13, "Permission denied", str(self))

        monkeypatch.setattr(Path, "mkdir", refuse)
    assert main(["demo", "--quick", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("vad demo: --out ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert afile.read_text() == "mine"


def test_vad_demo_refuses_a_folder_another_command_made(tmp_path, capsys):
    # no demo_settings.json and files the demo does not write (here a training run's): not written into
    from vad.cli import main

    out = tmp_path / "run"
    out.mkdir()
    (out / "last.pt").write_text("weights")
    (out / "config.json").write_text("{}")
    assert main(["demo", "--quick", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "not a demo folder" in err and "config.json, last.pt" in err and err.count("\n") == 1, err
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "last.pt"]


def test_a_stage_older_than_its_input_is_made_again(tmp_path, capsys):
    # a deleted run trained again: the predictions made from the old checkpoint are not reused
    import os

    from eval.demo import DemoRun
    from eval.demo_config import DemoConfig

    run = DemoRun(tmp_path, DemoConfig(), quick=True)
    ckpt, preds = tmp_path / "last.pt", tmp_path / "preds.jsonl"
    ckpt.write_text("old")
    preds.write_text("{}\n")
    os.utime(ckpt, ns=(1_000_000_000, 1_000_000_000))
    assert run.skip("predict", preds, (ckpt, tmp_path / "missing"))
    os.utime(ckpt, ns=(preds.stat().st_mtime_ns + 1, preds.stat().st_mtime_ns + 1))
    assert not run.skip("predict", preds, (ckpt,))
    assert "is older than" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_demo_stops_its_training_and_resumes_it(tmp_path, signum):
    # the signal to the demo's process alone (`kill PID`): the two training processes stop with a checkpoint
    # before the demo exits (they were left training), the demo says so in one line, and a rerun resumes
    out = tmp_path / "demo"
    cmd = [sys.executable, "-m", "vad.cli", "demo", "--quick", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 600
    while not (out / "runs" / "ego_status" / "losses.jsonl").exists() and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signum, err[-3000:]
    assert err.strip().splitlines()[-1].startswith("vad demo: interrupted"), err[-3000:]
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
    assert not left, left
    assert (out / "runs" / "ego_status" / "last.pt").exists()
    assert not list(out.glob("runs/*/summary.json"))  # neither trained on after the demo stopped
    again = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "runs/ego_status --resume" in again.stdout
    assert (out / "report" / "summary.json").exists()
