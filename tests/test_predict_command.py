"""`vad predict` on bad input and interruptions: one line `vad predict: ...` and exit code 2 (130 on Ctrl-C,
143 on SIGTERM), checked before any work where it can be, and never a half-written file left behind."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import data_tiny_nuscenes as tiny
import pytest
from vad_model_cases import one_thread

import vad.infer.predictor as predictor
from vad.cli import main
from vad.config import config_to_dict, resolve_config
from vad.data.convert import convert_dataset
from vad.model import build_model
from vad.train.checkpoint import save_checkpoint

REPO = Path(__file__).resolve().parents[1]
SMALL = ["data.image_size=[96,64]", "data.queue_length=0", "data.augment=false"]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(checkpoint of an untrained nano, records of the tiny dataset: its one scene in split 'train')."""
    root = tmp_path_factory.mktemp("predict")
    records = root / "records"
    convert_dataset(tiny.write_tiny_dataset(root / "ds"), tiny.VERSION, records, progress=False)
    cfg = resolve_config([REPO / "configs/nano.toml"], SMALL)
    ckpt = save_checkpoint(root / "last.pt", {"model": build_model(cfg).state_dict(), "step": 0,
                                              "config": config_to_dict(cfg)})
    return ckpt, records


def _predict(ckpt, records, out, *extra) -> int:
    with one_thread():
        return main(["predict", "--ckpt", str(ckpt), "--data", str(records), "--split", "train",
                     "--out", str(out), "--no-progress", *extra])


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_unknown_split_is_one_line(setup, tmp_path, capsys):
    ckpt, records = setup
    rc = main(["predict", "--ckpt", str(ckpt), "--data", str(records), "--split", "nosuch",
               "--out", str(tmp_path / "p.jsonl"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err == "vad predict: unknown split 'nosuch'; this records folder has: ['train', 'val']\n"


def test_cuda_without_gpu_is_refused_before_any_work(setup, tmp_path, capsys, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    ckpt, records = setup
    rc = _predict(ckpt, records, tmp_path / "sub" / "p.jsonl", "--device", "cuda")
    err = capsys.readouterr().err
    assert rc == 2
    assert err == ("vad predict: --device cuda: CUDA is not available on this machine "
                   "(torch.cuda.is_available() is False)\n")
    assert not (tmp_path / "sub").exists()


def test_out_folder_is_refused_before_any_work(setup, tmp_path, capsys, monkeypatch):
    ckpt, records = setup
    monkeypatch.setattr(predictor, "load_model", lambda *a: pytest.fail("predicted into a folder"))
    (tmp_path / "bad").mkdir()
    rc = _predict(ckpt, records, tmp_path / "bad")
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("vad predict: ") and "bad: is a folder" in err
    assert len(err.splitlines()) == 1
    assert _leftovers(tmp_path) == []


def test_corrupt_record_midway_leaves_no_temp_file(setup, tmp_path, capsys):
    ckpt, records = setup
    bad = tmp_path / "records"
    shutil.copytree(records, bad)
    token = json.loads((bad / "manifest.json").read_text())["splits"]["train"][3]
    (bad / "records" / f"{token}.npz").write_bytes(b"truncated")
    rc = _predict(ckpt, bad, tmp_path / "p.jsonl")
    err = capsys.readouterr().err
    assert rc == 2 and "not a readable record" in err and token in err
    assert _leftovers(tmp_path) == [] and not (tmp_path / "p.jsonl").exists()


def test_ctrl_c_removes_the_temp_file(setup, tmp_path, capsys, monkeypatch):
    ckpt, records = setup
    calls = []

    def lines_then_ctrl_c(*a):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return predictor_lines(*a)

    predictor_lines = predictor.prediction_lines
    monkeypatch.setattr(predictor, "prediction_lines", lines_then_ctrl_c)
    try:
        rc = _predict(ckpt, records, tmp_path / "p.jsonl")
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped `vad predict`")
    assert rc == 130
    assert capsys.readouterr().err == "vad predict: interrupted; nothing written\n"
    assert list(tmp_path.iterdir()) == []


def test_sigterm_removes_the_temp_file(setup, tmp_path):
    ckpt, records = setup
    # the process sends itself SIGTERM while writing its second sample
    code = (
        "import os, signal, sys\n"
        "import vad.infer.predictor as p\n"
        "lines, calls = p.prediction_lines, []\n"
        "def term(*a):\n"
        "    calls.append(1)\n"
        "    if len(calls) == 2:\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    return lines(*a)\n"
        "p.prediction_lines = term\n"
        "from vad.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    args = ["predict", "--ckpt", str(ckpt), "--data", str(records), "--split", "train",
            "--out", str(tmp_path / "p.jsonl"), "--no-progress"]
    r = subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, capture_output=True, text=True,
                       env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=300)
    assert r.returncode == 143, r.stdout + r.stderr
    assert r.stderr.strip().splitlines()[-1] == "vad predict: interrupted; nothing written"
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_device_auto_is_the_cpu_without_a_gpu(setup, tmp_path, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    seen = []
    real = predictor.predict

    def spy(ckpt, data, out, split, device, *rest):
        seen.append(device)
        return real(ckpt, data, out, split, device, *rest)

    monkeypatch.setattr(predictor, "predict", spy)
    ckpt, records = setup
    assert _predict(ckpt, records, tmp_path / "p.jsonl", "--device", "auto") == 0
    assert seen == ["cpu"] and (tmp_path / "p.jsonl").stat().st_size > 0


def test_set_changes_only_the_keys_it_names_on_top_of_the_checkpoints_config(setup, tmp_path):
    ckpt, _ = setup
    cfg = resolve_config([REPO / "configs/nano.toml"], [*SMALL, "predict.max_agents=5", "filter.backend=nlp"])
    path = save_checkpoint(tmp_path / "c.pt", {"model": build_model(cfg).state_dict(), "step": 0,
                                               "config": config_to_dict(cfg)})
    _, plain, _ = predictor.load_model(path)
    assert plain.predict.max_agents == 5 and plain.filter.backend == "nlp"
    _, changed, _ = predictor.load_model(path, sets=["predict.max_map=3"])
    assert changed.predict.max_map == 3
    assert changed.predict.max_agents == 5 and changed.filter.backend == "nlp"  # the checkpoint's, kept


def test_a_checkpoint_trained_from_backbone_weights_predicts_without_that_file(setup, tmp_path, capsys):
    # the checkpoint holds every weight: the file the backbone started from (another machine's path, or one
    # since moved) is not needed to read it back
    import torch
    import torchvision

    _, records = setup
    start = tmp_path / "r18.pt"
    torch.save(torchvision.models.resnet18(weights=None).state_dict(), start)
    trained = resolve_config([REPO / "configs/nano.toml"], [*SMALL, f'model.backbone_weights="{start}"'])
    path = save_checkpoint(tmp_path / "c.pt", {"model": build_model(trained).state_dict(), "step": 0,
                                               "config": config_to_dict(trained)})
    start.unlink()
    assert _predict(path, records, tmp_path / "p.jsonl") == 0, capsys.readouterr().err
    _, loaded, _ = predictor.load_model(path)
    assert loaded.model.backbone_weights == str(start)  # the saved config is reported as it was
