"""`vad bench train`: what its table reports is what its training runs did (threads per process, precision,
peak memory of the training process itself). The training runs are stand-ins that only record what they see."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from vad.cli import main

REPO = Path(__file__).resolve().parents[1]

# `vad train` as the bench launches it, with a Trainer that records torch's thread count and writes the two files
# the bench reads, instead of training. torch starts with OMP_NUM_THREADS threads, at most one per core: the
# stand-in starts with OMP_NUM_THREADS, as on a machine with enough cores (this one may have only two)
STAND_IN = """
import json, os, sys
from pathlib import Path
import torch
import vad.train.trainer as trainer
from vad.cli import main

argv = json.loads(sys.argv[1])
out = Path(argv[argv.index("--out") + 1])
threads = [int(os.environ["OMP_NUM_THREADS"])]
torch.get_num_threads = lambda: threads[0]
torch.set_num_threads = lambda n: threads.__setitem__(0, n)

class Trainer:
    def __init__(self, *args, **kwargs):
        out.mkdir(parents=True, exist_ok=True)
        (out / "threads").write_text(str(threads[0]))
        lines = [json.dumps({"step": i + 1, "time": float(i)}) for i in range(4)]
        (out / "losses.jsonl").write_text("\\n".join(lines) + "\\n")
        (out / "summary.json").write_text(json.dumps({"peak_memory_mb": 1.0}))
        raise trainer.TrainingError("stopped by the test")

trainer.Trainer = Trainer
main(argv)
"""


def _records(tmp_path: Path) -> Path:
    (tmp_path / "rec").mkdir()
    (tmp_path / "rec" / "manifest.json").write_text("{}")
    return tmp_path / "rec"


def test_bench_train_reports_the_threads_each_training_process_runs_with(tmp_path, monkeypatch, capsys):
    """torchrun sets WORLD_SIZE, and `vad train` divides torch's threads by it: the reported count must survive."""
    records = _records(tmp_path)
    real_run = subprocess.run
    seen: dict[int, int] = {}

    def launch(cmd, cwd=None, env=None, **kw):
        world = next((int(c.split("=")[1]) for c in cmd if c.startswith("--nproc_per_node=")), 1)
        child_env = {**env, "WORLD_SIZE": str(world)} if world > 1 else env
        argv = cmd[cmd.index("train"):]
        real_run([sys.executable, "-c", STAND_IN, json.dumps(argv)], cwd=cwd, env=child_env, check=False,
                 capture_output=True)
        seen[world] = int((Path(argv[argv.index("--out") + 1]) / "threads").read_text())
        return subprocess.CompletedProcess(cmd, 0, "", "")

    monkeypatch.setattr(subprocess, "run", launch)
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert main(["bench", "train", "--data", str(records), "--procs", "1,2", "--steps", "4", "--device", "cpu",
                 "--json"]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    assert {int(n): r["threads_per_process"] for n, r in runs.items()} == {1: 8, 2: 4}
    assert seen == {1: 8, 2: 4}


def test_peak_memory_is_the_training_process_own_not_its_parents(tmp_path):
    """A process started by a bigger one (the bench, torchrun) reports its own peak resident set."""
    parent = (
        "import subprocess, sys\n"
        "big = b'\\x01' * (2 << 30)\n"  # 2 GiB written, resident in the parent
        "code = 'from vad.train.trainer import _peak_rss_mib; print(_peak_rss_mib())'\n"
        "print(subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout)\n"
    )
    out = subprocess.run([sys.executable, "-c", parent], cwd=REPO, capture_output=True, text=True, check=True)
    peak = float(out.stdout)
    assert 0 < peak < 1536, peak  # importing torch and vad takes well under 1.5 GiB; the parent held 2 GiB


def _fake_runs(cmd, **kw):
    """A training run that only writes the files the bench reads."""
    out = Path(cmd[cmd.index("--out") + 1])
    out.mkdir(parents=True)
    (out / "losses.jsonl").write_text("".join(json.dumps({"step": i + 1, "time": float(i)}) + "\n" for i in range(4)))
    (out / "summary.json").write_text(json.dumps({"peak_memory_mb": 1.0}))
    return subprocess.CompletedProcess(cmd, 0, "", "")


def test_bench_train_header_names_bf16_autocast_where_the_runs_use_it(tmp_path, monkeypatch, capsys):
    """train.amp=bf16 trains under bf16 autocast on the CPU too (vad.train.trainer._autocast)."""
    records = _records(tmp_path)
    monkeypatch.setattr(subprocess, "run", _fake_runs)
    base = ["bench", "train", "--data", str(records), "--procs", "1", "--steps", "4", "--device", "cpu"]
    for amp, bf16 in (("bf16", True), ("auto", False), ("none", False)):
        assert main([*base, "--set", f"train.amp={amp}"]) == 0
        header = capsys.readouterr().out.splitlines()[0]
        assert ("bf16 autocast" in header) == bf16, (amp, header)
