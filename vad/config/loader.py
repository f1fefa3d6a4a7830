"""Build a `Config` from TOML presets and `--set` overrides, strictly.

Every key must name a dataclass field; every value must have the field's type. Errors name the key and
where it came from (a file path or `--set`). Presets hold only overrides of the dataclass defaults.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import types
import typing
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - python 3.10
    import tomli as tomllib

from vad.config.schema import Config


class ConfigError(ValueError):
    """A preset or override that does not fit the config schema."""


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _coerce(value: Any, tp: Any, key: str, origin: str) -> Any:
    """Check `value` against the annotation `tp`; return it converted (lists -> tuples, int -> float)."""
    org = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if org in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a, key, origin)
            except ConfigError as e:
                errors.append(str(e))
        reasons = "; ".join(e.split(": ", 1)[-1] for e in errors)
        raise ConfigError(f"{origin}: '{key}' = {value!r} does not match {tp} ({reasons})")
    if org is typing.Literal:
        if value not in args:
            raise ConfigError(f"{origin}: '{key}' = {value!r} is not one of {list(args)}")
        return value
    if org in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{origin}: '{key}' expects a list, got {value!r}")
        if org is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]", origin) for i, v in enumerate(value))
        if org is tuple and args:
            if len(args) != len(value):
                raise ConfigError(f"{origin}: '{key}' expects {len(args)} items, got {len(value)}")
            return tuple(_coerce(v, a, f"{key}[{i}]", origin) for i, (v, a) in enumerate(zip(value, args, strict=True)))
        inner = args[0] if args else Any
        return tuple(_coerce(v, inner, f"{key}[{i}]", origin) for i, v in enumerate(value))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{origin}: '{key}' expects true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{origin}: '{key}' expects an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{origin}: '{key}' expects a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{origin}: '{key}' expects a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{origin}: '{key}' expects a string, got {value!r}")
        return value
    if _is_dataclass_type(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{origin}: '{key}' is a section; expected a table, got {value!r}")
        return _build(tp, value, key, origin)
    raise ConfigError(f"{origin}: '{key}' has an unsupported field type {tp}")  # pragma: no cover


def _build(cls: type, overrides: dict, prefix: str, origin: str, base: Any = None) -> Any:
    """Instantiate dataclass `cls` from `base` (or its defaults) with `overrides` applied."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    current = base if base is not None else cls()
    changes = {}
    for k, v in overrides.items():
        full = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            valid = ", ".join(sorted(fields))
            raise ConfigError(f"{origin}: unknown key '{full}' (valid keys here: {valid})")
        tp = hints[k]
        if _is_dataclass_type(tp):
            if not isinstance(v, dict):
                raise ConfigError(f"{origin}: '{full}' is a section; expected a table, got {v!r}")
            changes[k] = _build(tp, v, full, origin, base=getattr(current, k))
        else:
            changes[k] = _coerce(v, tp, full, origin)
    try:
        return dataclasses.replace(current, **changes)
    except (ValueError, TypeError) as e:  # __post_init__ validation
        raise ConfigError(f"{origin}: {e}") from e


def _parse_set(item: str) -> tuple[list[str], Any]:
    if "=" not in item:
        raise ConfigError(f"--set: '{item}' is not of the form section.key=value")
    key, raw = item.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"--set: '{item}' has an empty key")
    try:  # TOML value syntax: 3, 2.5, true, "text", [1, 2]
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # bare words are strings: --set filter.backend=qp
    except RecursionError as e:
        raise ConfigError(f"--set: '{key}' has a value nested too deeply to read") from e
    return key.split("."), value


PRESETS = Path(__file__).resolve().parents[2] / "configs"  # the presets beside the package (a checkout)


def _presets_hint() -> str:
    return ", ".join(str(p) for p in sorted(PRESETS.glob("*.toml"))) or "none found"


def read_preset(path: str | Path) -> dict:
    """The tables of one TOML preset file, unchecked against the schema (ConfigError naming the file where it
    is missing, a folder or not readable TOML)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; give a TOML file (presets: {_presets_hint()})")
    if not path.is_file():
        hint = f"; did you mean {PRESETS / (path.name + '.toml')}?" if (PRESETS / f"{path.name}.toml").is_file() else ""
        raise ConfigError(f"{path}: config file not found{hint}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {e.start}); TOML files are UTF-8") from e
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read ({e.strerror})") from e
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from e
    except RecursionError as e:
        raise ConfigError(f"{path}: not valid TOML: arrays or tables nested too deeply to read") from e


def resolve_config(presets: list[str | Path] | None = None, sets: list[str] | None = None) -> Config:
    """Defaults <- each TOML preset in order <- the `--set a.b=v` overrides (in order: a later one wins)."""
    cfg = Config()
    for path in presets or []:
        cfg = _build(Config, read_preset(path), "", str(path), base=cfg)
    # every --set at once (a later one wins on the same key), so that the result is checked as a whole: keys
    # that are valid only together (train.epochs=0 with a time budget) need no particular order
    nested: dict = {}
    for item in sets or []:
        keys, value = _parse_set(item)
        node = nested
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item}: an earlier --set gave '{k}' a value; it is a section here")
        node[keys[-1]] = value
    if nested:
        cfg = _build(Config, nested, "", "--set " + " --set ".join(sets), base=cfg)
    return cfg


def load_config(path: str | Path | None = None, sets: list[str] | None = None) -> Config:
    """One preset file (or none) plus overrides."""
    return resolve_config([path] if path else [], sets)


def config_to_dict(cfg: Any) -> dict:
    """Plain JSON-able dict (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def config_from_dict(data: dict, origin: str = "<dict>") -> Config:
    """Inverse of `config_to_dict` (e.g. the config saved in a checkpoint), validated the same way."""
    return _build(Config, data, "", origin)
