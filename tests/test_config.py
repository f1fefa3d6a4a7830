"""Config: defaults, presets, --set overrides, and errors that name the key and the file."""

import json
from pathlib import Path

import pytest

from vad.cli import main
from vad.config import Config, ConfigError, config_to_dict, resolve_config
from vad.config.loader import config_from_dict

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.parametrize("preset", ["nano", "tiny", "base"])
def test_presets_load(preset):
    cfg = resolve_config([CONFIGS / f"{preset}.toml"])
    assert cfg.name == preset


def test_set_overrides_and_types():
    cfg = resolve_config([], ["train.steps=12", "train.lr=1e-3", "data.image_size=[64, 32]", "filter.backend=nlp"])
    assert cfg.train.steps == 12 and cfg.train.lr == 1e-3
    assert cfg.data.image_size == (64, 32)
    assert cfg.filter.backend == "nlp"
    # an int given for a float field is accepted as a float
    assert isinstance(resolve_config([], ["train.lr=1"]).train.lr, float)


@pytest.mark.parametrize(
    "item, fragment",
    [
        ("train.nope=1", "unknown key 'train.nope'"),
        ("nosection.x=1", "unknown key 'nosection'"),
        ("train.steps=abc", "'train.steps' expects an integer"),
        ("train.steps=1.5", "'train.steps' expects an integer"),
        ("filter.backend=cvx", "is not one of"),
        ("train=3", "'train' is a section"),
        ("novalue", "not of the form"),
    ],
)
def test_bad_overrides_name_the_key(item, fragment):
    with pytest.raises(ConfigError, match=fragment.replace("[", r"\[").replace("(", r"\(")):
        resolve_config([], [item])


def test_bad_file_names_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[train]\nstepz = 3\n")
    with pytest.raises(ConfigError, match=r"bad\.toml.*train\.stepz"):
        resolve_config([bad])
    with pytest.raises(ConfigError, match="not found"):
        resolve_config([tmp_path / "missing.toml"])
    broken = tmp_path / "broken.toml"
    broken.write_text("[train\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        resolve_config([broken])


def test_round_trip_through_dict():
    cfg = resolve_config([CONFIGS / "nano.toml"], ["train.steps=7"])
    assert config_from_dict(config_to_dict(cfg)) == cfg
    assert Config() == config_from_dict(config_to_dict(Config()))


def test_vad_config_json(capsys):
    assert main(["config", "--config", str(CONFIGS / "nano.toml"), "--set", "train.steps=3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["name"] == "nano" and out["train"]["steps"] == 3


def test_vad_config_error_exit_code(capsys):
    assert main(["config", "--set", "train.bogus=1"]) == 2
    assert "train.bogus" in capsys.readouterr().err


@pytest.mark.parametrize("command", [["data", "convert", "--dataroot", "d", "--version", "v1.0-mini"],
                                     ["data", "scenarionet", "--input", "d"]])
def test_converters_check_config_and_set_too(command, tmp_path, capsys):
    # no config key changes a conversion, but a bad key or file is an error before any input is read
    out = ["--out", str(tmp_path / "records")]
    assert main(command + out + ["--set", "train.bogus=1"]) == 2
    assert "train.bogus" in capsys.readouterr().err
    missing = tmp_path / "missing.toml"
    assert main(command + out + ["--config", str(missing)]) == 2
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "records").exists()


def test_set_overrides_are_checked_together_not_one_by_one():
    # steps=0 with epochs=0 is valid only beside a time budget: any order of the three works
    cfg = resolve_config([], ["train.epochs=0", "train.steps=0", "train.time_budget_s=5"])
    assert (cfg.train.steps, cfg.train.epochs, cfg.train.time_budget_s) == (0, 0, 5.0)
    assert resolve_config([], ["train.steps=3", "train.steps=7"]).train.steps == 7  # the later one wins
    with pytest.raises(ConfigError, match="time_budget_s"):
        resolve_config([], ["train.epochs=0", "train.steps=0"])
    with pytest.raises(ConfigError, match="train.bogus"):
        resolve_config([], ["train.steps=3", "train.bogus=1"])


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_number_that_is_not_finite_is_refused_by_name(value, tmp_path):
    with pytest.raises(ConfigError, match=r"'train.lr' expects a finite number"):
        resolve_config([], [f"train.lr={value}"])
    preset = tmp_path / "p.toml"
    preset.write_text(f"[train]\nlr = {value}\n")
    with pytest.raises(ConfigError, match=r"p.toml: 'train.lr' expects a finite number"):
        resolve_config([str(preset)], [])


def test_preset_path_mistakes_are_named_with_a_hint(tmp_path):
    with pytest.raises(ConfigError, match=r"nano: config file not found; did you mean .*configs/nano.toml\?"):
        resolve_config(["nano"], [])
    with pytest.raises(ConfigError, match=r"is a folder; give a TOML file \(presets: .*nano.toml"):
        resolve_config([str(tmp_path)], [])
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"[train]\n# caf\xe9\nlr = 1e-4\n")
    with pytest.raises(ConfigError, match=r"latin.toml: not a UTF-8 text file \(byte 13\)"):
        resolve_config([str(latin)], [])


def test_a_negative_seed_is_refused_by_key():
    with pytest.raises(ConfigError, match=r"seed = -1 must be >= 0"):
        resolve_config([], ["seed=-1"])


def test_a_value_nested_too_deeply_is_a_config_error(tmp_path):
    deep = "[" * 50_000 + "]" * 50_000
    path = tmp_path / "deep.toml"
    path.write_text(f"a = {deep}\n")
    with pytest.raises(ConfigError, match="deep.toml: not valid TOML: arrays or tables nested too deeply"):
        resolve_config([path])
    with pytest.raises(ConfigError, match="--set: 'train.lr' has a value nested too deeply"):
        resolve_config(sets=[f"train.lr={deep}"])
