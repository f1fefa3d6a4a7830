"""Bad arguments of the bench / sim / model commands: refused by flag in one line (exit 2) before any work,
nothing written; and what a run writes into its output folder (no stale files of an earlier run)."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from vad.cli import main

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SCENE = DATA / "nuscenes-mini-scenarionet" / "sd_nuscenes_v1.0-mini_scene-0061.pkl"


def _refused(argv: list[str], capsys, *words: str) -> str:
    """argv ends with exit 2 (argparse's SystemExit or the command's return) and one message naming `words`."""
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    assert code == 2, argv
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    for w in words:
        assert w in last, (w, last)
    return last


def _help(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse's line wrapping undone


# 1. bench train


def test_bench_train_refuses_bad_procs_and_too_few_steps(capsys):
    _refused(["bench", "train", "--procs", "0"], capsys, "--procs", ">= 1")
    _refused(["bench", "train", "--procs", "1,a"], capsys, "--procs", "'a'")
    _refused(["bench", "train", "--steps", "3"], capsys, "--steps", ">= 4")
    assert "at least 4" in _help(["bench", "train"], capsys)


def test_bench_train_refuses_a_data_folder_without_records(tmp_path, capsys):
    _refused(["bench", "train", "--data", str(tmp_path / "nope")], capsys, "--data", "manifest.json")


def test_bench_train_gives_the_training_runs_absolute_paths(tmp_path, monkeypatch, capsys):
    """The runs start in the repository: relative --data / --config must still mean the caller's."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rec1").mkdir()
    (tmp_path / "rec1" / "manifest.json").write_text("{}")
    (tmp_path / "my.toml").write_text('name = "mine"\n')
    seen = []

    def fake_run(cmd, **kw):
        seen.append(cmd)
        return subprocess.CompletedProcess(cmd, 1, "", "stopped by the test")

    monkeypatch.setattr(subprocess, "run", fake_run)
    assert main(["bench", "train", "--config", "my.toml", "--data", "rec1", "--procs", "1", "--steps", "4",
                 "--device", "cpu"]) == 1
    cmd = seen[0]
    for flag, want in (("--data", tmp_path / "rec1"), ("--config", tmp_path / "my.toml")):
        value = cmd[cmd.index(flag) + 1]
        assert Path(value).is_absolute() and Path(value) == want.resolve(), (flag, value)
    assert Path(cmd[cmd.index("--out") + 1]).is_absolute()
    capsys.readouterr()


# 2. silent wrong results: refused by flag


@pytest.mark.parametrize("argv, words", [
    (["--max-keyframes", "0"], ("--max-keyframes", ">= 1")),
    (["--max-keyframes", "-1"], ("--max-keyframes", ">= 1")),
    (["--worst", "-1"], ("--worst", ">= 0")),
    (["--nlp-stride", "0"], ("--nlp-stride", ">= 1")),
    (["--seed", "-1"], ("--seed", ">= 0")),
])
def test_bench_real_refuses_bad_counts(argv, words, tmp_path, capsys):
    out = tmp_path / "b"
    _refused(["bench", "real", "--data", str(tmp_path), "--out", str(out), *argv], capsys, *words)
    assert not out.exists()


def test_run_bench_refuses_bad_counts_itself(tmp_path):
    from eval.real.bench import run_bench

    for kw in ({"max_keyframes": 0}, {"max_keyframes": -1}, {"worst": -1}):
        with pytest.raises(ValueError, match="must be"):
            run_bench(str(tmp_path), str(tmp_path / "o"), None, None, None, ("qp",), **kw)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, words", [
    (["--seconds", "0"], ("--seconds", "> 0")),
    (["--seconds", "-5"], ("--seconds", "> 0")),
    (["--seconds", "0.01"], ("--seconds 0.01", "at least 0.1")),
    (["--seconds", "inf"], ("--seconds", "finite")),
    (["--seconds", "nan"], ("--seconds", "finite")),
    (["--seed", "-1"], ("--seed", ">= 0")),
    (["--episodes", "0"], ("--episodes", ">= 1")),
])
def test_bench_highway_refuses_bad_numbers(argv, words, tmp_path, capsys):
    out = tmp_path / "hw"
    _refused(["bench", "highway", "--scenarios", "intersection", "--planners", "idm", "--filter", "none",
              "--out", str(out), *argv], capsys, *words)
    assert not out.exists()


def test_highway_episode_length_is_the_given_one():
    from eval.highway.env import DURATION_S
    from eval.highway.episode import episode_steps

    assert episode_steps("highway") == 10 * DURATION_S["highway"]  # None: the scenario's length, not 0 -> default
    assert episode_steps("intersection", 30.0) == 300  # longer than the env's default
    for bad in (0.0, 0.01, float("nan")):
        with pytest.raises(ValueError, match="at least 0.1"):
            episode_steps("highway", bad)


def test_highway_env_time_limit_follows_the_episode():
    pytest.importorskip("highway_env")
    from eval.highway.env import make_env

    env = make_env("intersection", duration=30.0)
    try:
        assert env.unwrapped.config["duration"] == 30.0
    finally:
        env.close()


@pytest.mark.parametrize("argv, words", [
    (["--seconds", "0.05"], ("--seconds 0.05", "at least 0.1")),
    (["--seconds", "inf"], ("--seconds", "finite")),
    (["--seconds", "0"], ("--seconds", "> 0")),
    (["--seed", "-1"], ("--seed", ">= 0")),
    (["--episodes", "0"], ("--episodes", ">= 1")),
])
def test_sim_refuses_bad_numbers(argv, words, tmp_path, capsys):
    out = tmp_path / "sim"
    _refused(["sim", "--filter", "none", "--out", str(out), *argv], capsys, *words)
    assert not out.exists()



# 3. vad sim: the checkpoint before episode 1, nothing written on an error


def test_sim_checks_the_checkpoint_before_the_first_episode(tmp_path, capsys, monkeypatch):
    import vad.sim.episode

    ran = []
    monkeypatch.setattr(vad.sim.episode, "run_episode", lambda *a, **k: ran.append(a) or 1 / 0)
    out = tmp_path / "sim"
    _refused(["sim", "--planner", "privileged,vad", "--ckpt", str(tmp_path / "nope.pt"), "--filter", "none",
              "--out", str(out)], capsys, "nope.pt", "checkpoint not found")
    _refused(["sim", "--planner", "vad", "--ckpt", str(tmp_path), "--filter", "none", "--out", str(out)],
             capsys, "--ckpt", "a folder; give", "last.pt")
    assert not ran and not out.exists()


def test_sim_error_in_a_later_episode_writes_nothing_and_ends_the_bar_first(tmp_path, capsys, monkeypatch):
    import vad.sim.episode

    real = vad.sim.episode.run_episode

    def fake(i, seed, planner, flt, seconds, **kw):
        if planner == "constant_velocity":
            raise ValueError("broken on purpose")
        return real(i, seed, planner, flt, seconds, **kw)

    monkeypatch.setattr(vad.sim.episode, "run_episode", fake)
    out = tmp_path / "sim"
    out.mkdir()
    (out / "episode0_privileged_qp.gif").write_bytes(b"old")  # an earlier run's: untouched on an error
    assert main(["sim", "--planner", "privileged,constant_velocity", "--filter", "none", "--episodes", "1",
                 "--seconds", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = re.split(r"[\r\n]", err)
    assert any(ln.startswith("vad sim: episode 0 (constant_velocity + filter none): broken") for ln in lines), err
    assert sorted(p.name for p in out.iterdir()) == ["episode0_privileged_qp.gif"]  # no GIF of episode 1


# 4. output paths that are files: refused before any work


@pytest.mark.parametrize("argv", [
    ["sim", "--filter", "none"],
    ["bench", "highway", "--scenarios", "intersection", "--planners", "idm", "--filter", "none"],
    ["bench", "real", "--data", "."],
])
def test_an_output_folder_that_is_a_file_is_refused_first(argv, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    _refused([*argv, "--out", str(afile)], capsys, "--out", "is a file")
    assert afile.read_text() == "mine"


# 5. one-line errors instead of tracebacks


def test_bench_data_errors_are_one_line(tmp_path, capsys):
    _refused(["bench", "data", "--scenes", "0"], capsys, "--scenes", ">= 1")
    _refused(["bench", "data", "--seed", "-1"], capsys, "--seed", ">= 0")
    _refused(["bench", "data", "--samples", "-1"], capsys, "--samples", ">= 0")
    _refused(["bench", "data", "--dataroot", str(tmp_path / "nope"), "--version", "v1.0-synth"], capsys,
             "vad bench data:", "nope", "does not exist")
    _refused(["bench", "data", "--dataroot", str(tmp_path), "--version", "v1.0-mini"], capsys,
             "vad bench data:", "v1.0-mini", "version folder not found")
    _refused(["bench", "data", "--version", "v1.0-mini"], capsys, "vad bench data:", "--version needs --dataroot")


def test_model_commands_refuse_bad_devices_and_cameras(capsys, monkeypatch):
    import torch

    _refused(["model", "summary", "--cameras", "0"], capsys, "--cameras", ">= 1")
    _refused(["model", "summary", "--cameras", "-1"], capsys, "--cameras")
    _refused(["model", "summary", "--cameras", "7"], capsys, "vad model summary: --cameras 7", "1..6")
    _refused(["model", "summary", "--device", "gpu"], capsys, "--device", "invalid choice")
    _refused(["bench", "model", "--device", "gpu"], capsys, "--device", "invalid choice")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    _refused(["model", "summary", "--device", "cuda"], capsys, "vad model summary: --device cuda", "no CUDA")
    _refused(["bench", "model", "--device", "cuda"], capsys, "vad bench model: --device cuda", "no CUDA")


def test_bench_model_bad_counts_exit_2(capsys):
    _refused(["bench", "model", "--batch", "0"], capsys, "--batch", ">= 1")
    _refused(["bench", "model", "--iters", "0"], capsys, "--iters", ">= 1")
    _refused(["bench", "model", "--warmup", "-1"], capsys, "--warmup", ">= 0")


# 7. stale files of an earlier run


def test_sim_rerun_replaces_its_own_gifs_only(tmp_path, capsys, monkeypatch):
    out = tmp_path / "sim1"
    out.mkdir()
    for name in ("episode0_constant_velocity_none.gif", "episode0_privileged_qp.gif"):
        (out / name).write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    (out / "episode0_mine.gif").write_bytes(b"mine")  # not a name this command writes
    assert main(["sim", "--planner", "privileged", "--filter", "none", "--episodes", "1", "--seconds", "1",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["episode0_mine.gif", "episode0_privileged_none.gif",
                                                     "notes.txt", "summary.json", "summary.md"]
    assert json.loads((out / "summary.json").read_text())["gifs"] == [str(out / "episode0_privileged_none.gif")]


@pytest.mark.slow
@pytest.mark.skipif(not SCENE.is_file(), reason=f"real nuScenes data not found in {DATA}")
def test_bench_real_rerun_removes_the_earlier_worst_plots(tmp_path, capsys):
    records = tmp_path / "records"
    assert main(["data", "scenarionet", "--input", str(SCENE), "--out", str(records)]) == 0
    out = tmp_path / "b"
    out.mkdir()
    for k in range(1, 8):
        (out / f"worst_{k:02d}.png").write_bytes(b"old")
    (out / "worst_notes.txt").write_text("mine")
    assert main(["bench", "real", "--data", str(records), "--out", str(out), "--backends", "qp",
                 "--max-keyframes", "1", "--worst", "1"]) == 0
    capsys.readouterr()
    names = sorted(p.name for p in out.iterdir())
    assert names == ["report.md", "rows.csv", "summary.json", "worst_01.png", "worst_notes.txt"]
    assert (out / "worst_01.png").stat().st_size > 1000
    assert json.loads((out / "summary.json").read_text())["meta"]["keyframes"] == 1


# 8. help text


def test_help_shows_defaults_and_measured_times(capsys):
    hw = _help(["bench", "highway"], capsys)
    assert "episodes per scenario, planner and filter (default 3)" in hw and "(default 0)" in hw
    assert "seed of the synthetic world (default 0)" in _help(["bench", "data"], capsys)
    assert "print the results as one JSON object" in _help(["bench", "train"], capsys)
    real = _help(["bench", "real"], capsys)
    assert "10 minutes" not in real and "100 s" in real
    doc = (Path(__file__).resolve().parents[1] / "docs" / "closed_loop.md").read_text()
    assert "ten minutes" not in doc and "10 minutes" not in doc


@pytest.mark.parametrize("flag", ["--planner", "--filter"])
def test_sim_with_no_planner_or_filter_is_refused(tmp_path, capsys, flag):
    _refused(["sim", flag, " , ", "--episodes", "1", "--seconds", "1", "--out", str(tmp_path / "s")], capsys,
             flag, "names none")
    assert not (tmp_path / "s").exists()


def test_convert_says_a_missing_dataroot_does_not_exist(tmp_path, capsys):
    _refused(["data", "convert", "--dataroot", str(tmp_path / "nope"), "--version", "v1.0-synth",
              "--out", str(tmp_path / "r")], capsys, "nope: dataroot does not exist")


def test_bench_real_on_records_without_the_all_split_says_to_give_one(tmp_path, capsys):
    from vad.data.manifest import Manifest, save_manifest

    save_manifest(tmp_path / "rec", Manifest("nuscenes", "v1.0-synth", "", {"train": [], "val": []}))
    _refused(["bench", "real", "--data", str(tmp_path / "rec"), "--out", str(tmp_path / "b"), "--backends", "qp"],
             capsys, "--split all: unknown split 'all'", "['train', 'val']", "give --split")


@pytest.mark.parametrize(
    "argv, flags",
    [
        (["filter", "--preds", "{in}", "--out", "{same}"], ("--out", "--preds")),
        (["filter", "--scenes", "{in}", "--out", "{same}"], ("--out", "--scenes")),
        (["predict", "--ckpt", "{in}", "--data", "{tmp}", "--out", "{same}"], ("--out", "--ckpt")),
        (["eval", "--preds", "{in}", "--data", "{tmp}", "--write-oracle-scenes", "{same}"],
         ("--write-oracle-scenes", "--preds")),
    ],
    ids=["filter-preds", "filter-scenes", "predict-ckpt", "eval-oracle"],
)
def test_an_output_file_that_is_the_input_is_refused(argv, flags, tmp_path, capsys):
    """The input (a predictions file, a checkpoint) would be replaced by the output: refused, left as it was."""
    src = tmp_path / "input.jsonl"
    src.write_text('{"token": "t"}\n')
    same = tmp_path / "sub" / ".." / "input.jsonl"  # the same file by another name
    (tmp_path / "sub").mkdir()
    args = [a.format(**{"in": src, "same": same, "tmp": tmp_path}) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f"{flags[0]} {same}: is the input {flags[1]} {src}" in err
    assert src.read_text() == '{"token": "t"}\n'


@pytest.mark.parametrize("argv, says", [
    (["--set", "filter.time_budget_ms=20"], "--set filter.time_budget_ms=20: the demo passes --set to its training "
                                            "runs only"),
    (["--set", "eval.num_plots=2"], "run `vad eval` on the demo's files"),
    (["--config", str(REPO / "configs" / "tiny.toml")], "the demo reads only its [demo] section"),
])
def test_demo_refuses_settings_it_would_ignore(tmp_path, capsys, argv, says):
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vad demo: ") and says in err and err.count("\n") == 1, err
    assert not out.exists()  # refused before any stage
