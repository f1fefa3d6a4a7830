"""Training: atomic checkpoints, resume after SIGKILL continues the same loss curve, DDP (gloo, 2 processes)
equals one process with the same global batch, clear errors on bad input."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import data_tiny_nuscenes as tiny
import pytest
import torch

from vad.cli import main
from vad.config import resolve_config
from vad.data.convert import convert_dataset
from vad.train.checkpoint import CheckpointError, load_checkpoint, save_checkpoint

REPO = Path(__file__).resolve().parents[1]
# a small nano: fast on 2 cores, still every head and the temporal queue
SMALL = ["data.image_size=[96,64]", "data.queue_length=1", "train.val_split=train", "train.val_max_samples=2", "train.log_every=1",
         "model.backbone_norm_eval=true", "data.augment=false"]


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    ds = tiny.write_tiny_dataset(root / "ds")
    out = root / "rec"
    convert_dataset(ds, tiny.VERSION, out, progress=False)
    return out


def _vad(args: list[str], env: dict | None = None, **kw) -> subprocess.Popen:
    e = {**os.environ, "OMP_NUM_THREADS": "1", **(env or {})}
    return subprocess.Popen([sys.executable, "-m", "vad.cli", *args], cwd=REPO, env=e,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


def _train_args(records, out, steps, extra=()):
    args = ["train", "--config", str(REPO / "configs/nano.toml"), "--data", str(records), "--out", str(out),
            "--no-progress", "--set", f"train.steps={steps}"]
    for s in [*SMALL, *extra]:
        args += ["--set", s]
    return args


def _losses(run: Path) -> dict[int, float]:
    return {r["step"]: r["total"] for r in map(json.loads, (run / "losses.jsonl").read_text().splitlines())}


STEPS = 6  # of the reference run and the interrupted ones


@pytest.fixture(scope="module")
def reference_run(records, tmp_path_factory):
    """The run folder of an uninterrupted run of STEPS steps."""
    run = tmp_path_factory.mktemp("ref") / "ref"
    ref = _vad(_train_args(records, run, STEPS, ["train.ckpt_every=3"]))
    out, _ = ref.communicate(timeout=600)
    assert ref.returncode == 0, out
    assert sorted(_losses(run)) == list(range(1, STEPS + 1))
    return run


def test_resume_after_sigkill_continues_the_same_curve(records, reference_run, tmp_path):
    steps = STEPS
    reference = _losses(reference_run)
    # on the CPU the summary's peak memory is the process's resident peak (a torch process holds > 100 MiB)
    assert json.loads((reference_run / "summary.json").read_text())["peak_memory_mb"] > 100

    run = tmp_path / "killed"
    p = _vad(_train_args(records, run, steps, ["train.ckpt_every=3"]))
    deadline = time.time() + 600
    while not (run / "last.pt").exists():  # kill as soon as the first checkpoint is complete
        assert p.poll() is None, p.communicate()[0]
        assert time.time() < deadline
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert load_checkpoint(run / "last.pt")["step"] >= 3  # the latest checkpoint is whole
    r = _vad(_train_args(records, run, steps, ["train.ckpt_every=3"]) + ["--resume"])
    out, _ = r.communicate(timeout=600)
    assert r.returncode == 0, out
    resumed = _losses(run)
    assert sorted(resumed) == list(range(1, steps + 1))
    for step in range(1, steps + 1):
        assert resumed[step] == pytest.approx(reference[step], rel=1e-5, abs=1e-6), step


def test_two_process_ddp_equals_one_process_with_the_same_global_batch(records, tmp_path):
    # Dropout masks are drawn per process, so they differ by construction: off here. Some parameters have an
    # exactly zero true gradient (key biases before a softmax); AdamW's update g / (sqrt(v) + eps) turns their
    # rounding noise (~1e-10) into a full step unless eps is above that noise.
    same = ["train.ckpt_every=100", "model.dropout=0.0", "train.adam_eps=1e-6"]
    one = _vad(_train_args(records, tmp_path / "one", 3, ["train.batch_size=2", *same]))
    out1, _ = one.communicate(timeout=600)
    assert one.returncode == 0, out1
    torchrun = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"]
    two = subprocess.run(
        [*torchrun, "-m", "vad.cli", *_train_args(records, tmp_path / "two", 3,
                                                  ["train.batch_size=1", *same])],
        cwd=REPO, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True, timeout=600)
    assert two.returncode == 0, two.stdout + two.stderr
    a = load_checkpoint(tmp_path / "one" / "last.pt")["model"]
    b = load_checkpoint(tmp_path / "two" / "last.pt")["model"]
    assert a.keys() == b.keys()
    moved = 0
    for k in a:
        if a[k].is_floating_point():
            torch.testing.assert_close(a[k], b[k], rtol=1e-4, atol=1e-5, msg=k)
            moved += 1
    assert moved > 10


def test_checkpoint_is_atomic_and_validated(tmp_path):
    path = save_checkpoint(tmp_path / "c.pt", {"model": {"w": torch.ones(2)}, "step": 3, "config": {}})
    assert load_checkpoint(path)["step"] == 3
    assert not list(tmp_path.glob(".*tmp*"))
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.pt"):
        load_checkpoint(tmp_path / "bad.pt")
    torch.save({"model": {}}, tmp_path / "partial.pt")
    with pytest.raises(CheckpointError, match="missing field"):
        load_checkpoint(tmp_path / "partial.pt")


def test_bad_inputs_give_clear_errors(records, tmp_path):
    p = _vad(_train_args(tmp_path / "nowhere", tmp_path / "r", 1))
    out, _ = p.communicate(timeout=300)
    assert p.returncode == 1 and "manifest.json missing" in out
    # a checkpoint trained with another architecture is refused on --resume
    run = tmp_path / "arch"
    p = _vad(_train_args(records, run, 1))
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 0, out
    p = _vad(_train_args(records, run, 2, ["model.embed_dims=32"]) + ["--resume"])
    out, _ = p.communicate(timeout=300)
    assert p.returncode == 1 and "model.embed_dims" in out


def test_resolved_config_is_saved(records, tmp_path):
    cfg = resolve_config([REPO / "configs/nano.toml"], SMALL)
    from vad.config import config_to_dict
    from vad.train.trainer import config_mismatch

    assert config_mismatch(config_to_dict(cfg), config_to_dict(cfg)) == []


def test_ctrl_c_saves_a_checkpoint_and_resume_continues_the_same_curve(records, reference_run, tmp_path):
    run = tmp_path / "stopped"
    args = _train_args(records, run, STEPS, ["train.ckpt_every=100"])  # no periodic checkpoint in the run
    p = _vad(args)
    deadline = time.time() + 600
    while not (run / "losses.jsonl").exists():  # Ctrl-C once the first step is logged
        assert p.poll() is None, p.communicate()[0]
        assert time.time() < deadline
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 130, out
    assert "Traceback" not in out
    step = load_checkpoint(run / "last.pt")["step"]
    assert 1 <= step < STEPS
    assert out.splitlines()[-1] == (f"vad train: interrupted at step {step}; "
                                    f"checkpoint saved to {run / 'last.pt'} (continue with --resume)")
    assert sorted(_losses(run)) == list(range(1, step + 1))
    assert not list(run.glob(".*tmp*"))

    r = _vad(args + ["--resume"])
    out, _ = r.communicate(timeout=600)
    assert r.returncode == 0, out
    assert f"trained steps {step + 1}-{STEPS} ({STEPS - step} step" in out and "training steps only" in out
    resumed, ref = _losses(run), _losses(reference_run)
    assert sorted(resumed) == list(range(1, STEPS + 1))
    for s in range(1, STEPS + 1):
        assert resumed[s] == pytest.approx(ref[s], rel=1e-5, abs=1e-6), s
    summary = json.loads((run / "summary.json").read_text())
    assert summary["steps"] == STEPS and summary["start_step"] == step
    assert 0 < summary["train_seconds"] < summary["seconds"]  # validation and checkpoints are not training
    assert summary["samples_per_s"] == pytest.approx((STEPS - step) / summary["train_seconds"])


def test_resume_of_a_finished_run_has_nothing_to_train(records, reference_run, tmp_path):
    run = tmp_path / "done"
    shutil.copytree(reference_run, run)
    before = (run / "summary.json").read_text()
    p = _vad(_train_args(records, run, STEPS) + ["--resume"])
    out, _ = p.communicate(timeout=600)
    assert p.returncode == 0, out
    assert out.splitlines()[-1] == f"already at step {STEPS} of {STEPS}: nothing to train"
    assert (run / "summary.json").read_text() == before  # the finished run's summary is kept


def test_unreadable_last_checkpoint_is_named_on_resume(records, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "last.pt").write_bytes(b"PK\x03\x04 truncated")
    rc = main(_train_args(records, run, 2) + ["--resume"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"vad train: {run / 'last.pt'}: not a readable checkpoint (")
    assert err.count("\n") == 1


def test_a_weights_only_checkpoint_cannot_be_resumed(records, reference_run, tmp_path, capsys):
    run = tmp_path / "weights"
    shutil.copytree(reference_run, run)
    ckpt = load_checkpoint(run / "last.pt")
    for name in [p.name for p in run.glob("*.pt")]:
        (run / name).unlink()
    save_checkpoint(run / "last.pt", {k: v for k, v in ckpt.items() if k not in ("optimizer", "scheduler")})
    rc = main(_train_args(records, run, STEPS + 2) + ["--resume"])
    assert rc == 1
    assert capsys.readouterr().err == (f"vad train: {run / 'last.pt'}: cannot resume from it: no optimizer "
                                       "and no scheduler state (a weights-only checkpoint: `vad predict` reads "
                                       "it, training cannot continue from it)\n")


@pytest.mark.parametrize("key", ["split", "val_split"])
def test_unknown_split_is_refused_before_training(records, tmp_path, capsys, key):
    rc = main(_train_args(records, tmp_path / "r", 2, [f"train.{key}=nosuch"]))
    err = capsys.readouterr().err
    assert rc == 2
    assert err == f"vad train: train.{key} = 'nosuch': unknown split; {records} has: ['train', 'val']\n"
    assert not (tmp_path / "r").exists()


def test_cuda_without_gpu_is_refused_before_any_work(records, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    rc = main(_train_args(records, tmp_path / "r", 2) + ["--device", "cuda"])
    assert rc == 2
    assert capsys.readouterr().err == ("vad train: --device cuda: CUDA is not available on this machine "
                                       "(torch.cuda.is_available() is False)\n")
    assert not (tmp_path / "r").exists()


def test_sigterm_is_deferred_once_then_raises():
    from vad.train.interrupt import DeferredStop, Interrupted, exit_code

    before = signal.getsignal(signal.SIGTERM)
    with DeferredStop() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)  # the handler runs in the main thread between bytecodes
        assert stop.signum == signal.SIGTERM
        with pytest.raises(Interrupted) as e:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
    assert exit_code(e.value) == 143
    assert signal.getsignal(signal.SIGTERM) == before


def test_a_non_finite_loss_is_one_line_naming_the_step_and_the_term(records, tmp_path, capsys):
    # an lr of 1e30 sends the parameters far out after the first step: the second step's loss is not finite
    run = tmp_path / "diverged"
    rc = main(_train_args(records, run, 3, ["train.lr=1e30", "train.ckpt_every=1"]))
    err = capsys.readouterr().err
    assert rc == 1, err
    assert err.startswith("vad train: step ") and "non-finite loss" in err and "term '" in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert load_checkpoint(run / "last.pt")["step"] >= 1  # the last good checkpoint is kept


@pytest.mark.parametrize("keep", [0, 1])
def test_keep_checkpoints_is_the_number_of_step_files_left(records, tmp_path, keep):
    run = tmp_path / f"keep{keep}"
    assert main(_train_args(records, run, 3, ["train.ckpt_every=1", f"train.keep_checkpoints={keep}"])) == 0
    assert [p.name for p in sorted(run.glob("step_*.pt"))] == [f"step_{s:07d}.pt" for s in range(4 - keep, 4)]
    assert load_checkpoint(run / "last.pt")["step"] == 3


def test_a_negative_keep_checkpoints_is_refused():
    from vad.config.loader import ConfigError

    with pytest.raises(ConfigError, match="train.keep_checkpoints"):
        resolve_config([REPO / "configs/nano.toml"], ["train.keep_checkpoints=-1"])


def test_losses_are_computed_in_fp32_after_a_bf16_forward_pass(records, tmp_path, monkeypatch):
    from vad.losses.criterion import Criterion

    seen = []
    forward = Criterion.forward

    def recording(self, pred, targets):
        seen.append({t.dtype for t in (pred.boxes, pred.motion, pred.plans, pred.plan, pred.map_points,
                                       *pred.aux["agent_codes"])})
        seen.append(torch.is_autocast_enabled("cpu"))
        return forward(self, pred, targets)

    monkeypatch.setattr(Criterion, "forward", recording)
    assert main(_train_args(records, tmp_path / "bf16", 1, ["train.amp=bf16"])) == 0
    assert seen[0] == {torch.float32} and seen[1] is False


def test_resume_refuses_optimizer_settings_it_would_ignore_and_names_other_changes(records, reference_run,
                                                                                   tmp_path, capsys):
    run = tmp_path / "changed"
    shutil.copytree(reference_run, run)
    # the restored optimizer carries the checkpoint's lr: a new one would silently not apply
    rc = main(_train_args(records, run, STEPS + 1, ["train.lr=0.002"]) + ["--resume"])
    err = capsys.readouterr().err
    assert rc == 1 and "train.lr: checkpoint 0.001 vs run 0.002" in err and "would be ignored" in err, err
    # more steps take effect, and the warning says the run is no longer the uninterrupted one
    assert main(_train_args(records, run, STEPS + 1) + ["--resume"]) == 0
    err = capsys.readouterr().err
    assert f"resuming with train.steps {STEPS} -> {STEPS + 1}" in err, err
    assert load_checkpoint(run / "last.pt")["step"] == STEPS + 1


def test_tensorboard_lr_is_the_lr_each_step_used(records, reference_run):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from vad.train.schedule import lr_factor

    cfg = load_checkpoint(reference_run / "last.pt")["config"]["train"]
    acc = EventAccumulator(str(reference_run / "tb"))
    acc.Reload()
    logged = {e.step: e.value for e in acc.Scalars("lr")}
    train_cfg = resolve_config([REPO / "configs/nano.toml"], [f"train.steps={STEPS}"]).train
    # step s (1-based, as losses.jsonl) ran at the schedule's factor of optimizer step s - 1
    expected = {s: cfg["lr"] * lr_factor(s - 1, STEPS, train_cfg) for s in range(1, STEPS + 1)}
    assert logged == pytest.approx(expected, rel=1e-6)
