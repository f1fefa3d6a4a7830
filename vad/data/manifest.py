"""The manifest of a records folder (`RECORDS/manifest.json`) and `RecordStore`, the reader of a folder.

Layout of a records folder:
    RECORDS/manifest.json             format version, source, dataset version, dataroot, splits, counts
    RECORDS/records/<token>.npz       one `SceneRecord` per keyframe (vad.data.record)

`splits` maps a split name to its sample tokens in scene order (scenes in split order, keyframes in time
order). Image paths inside records are relative to `dataroot`, so a folder stays usable when the dataset
moves: pass `dataroot=` to `RecordStore` to override the stored one.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from vad.data.record import (
    FORMAT_VERSION,
    RecordFormatError,
    SceneRecord,
    load_record,
    record_path,
    token_problem,
)

MANIFEST_NAME = "manifest.json"


class UnknownSplitError(KeyError):
    """A split name the records folder does not have (the message lists those it has)."""

    def __str__(self) -> str:  # the message as written, not KeyError's repr of it
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class Manifest:
    source: str  # "nuscenes" (devkit converter) or "scenarionet"
    version: str  # dataset version, e.g. "v1.0-mini", "v1.0-synth"
    dataroot: str  # where image paths are relative to ("" when the records hold no images)
    splits: dict[str, list[str]]  # split name -> sample tokens in scene order
    format_version: int = FORMAT_VERSION
    counts: dict[str, int] = field(default_factory=dict)  # split name -> number of records
    extra: dict[str, Any] = field(default_factory=dict)  # JSON-able: converter settings, scene names, ...

    def tokens(self, split: str) -> list[str]:
        if split not in self.splits:
            raise UnknownSplitError(
                f"unknown split {split!r}; this records folder has: {sorted(self.splits)}")
        return list(self.splits[split])


def save_manifest(records_dir: str | os.PathLike, manifest: Manifest) -> Path:
    """Write RECORDS/manifest.json atomically; counts are recomputed from the splits."""
    path = Path(records_dir) / MANIFEST_NAME
    data = asdict(manifest)
    data["counts"] = {k: len(v) for k, v in manifest.splits.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)
    return path


def load_manifest(records_dir: str | os.PathLike) -> Manifest:
    """Read and validate RECORDS/manifest.json; RecordFormatError names the file and the field."""
    path = Path(records_dir) / MANIFEST_NAME
    if not path.is_file():
        raise RecordFormatError(f"{path}: manifest not found (is {records_dir} a records folder?)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RecordFormatError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, dict):
        raise RecordFormatError(f"{path}: must be a JSON object")
    version = data.get("format_version")
    if version != FORMAT_VERSION:
        raise RecordFormatError(
            f"{path}: records format version {version!r}, this code reads version {FORMAT_VERSION}; "
            "convert the dataset again"
        )
    for name, kind in (("source", str), ("version", str), ("dataroot", str), ("splits", dict)):
        if name not in data:
            raise RecordFormatError(f"{path}: field '{name}' missing")
        if not isinstance(data[name], kind):
            raise RecordFormatError(f"{path}: field '{name}' must be a {kind.__name__}")
    for split, tokens in data["splits"].items():
        if not isinstance(tokens, list) or not all(isinstance(t, str) for t in tokens):
            raise RecordFormatError(f"{path}: field 'splits.{split}' must be a list of sample tokens")
        bad = next((t for t in tokens if token_problem(t)), None)
        if bad is not None:
            raise RecordFormatError(f"{path}: field 'splits.{split}' holds the sample token "
                                    f"{token_problem(bad)}")
    known = {"source", "version", "dataroot", "splits", "format_version", "counts", "extra"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise RecordFormatError(f"{path}: unknown fields {unknown}; valid: {sorted(known)}")
    return Manifest(**data)


class RecordStore:
    """Read access to one records folder: manifest, records by token, image paths resolved."""

    def __init__(self, records_dir: str | os.PathLike, dataroot: str | os.PathLike | None = None):
        self.records_dir = Path(records_dir)
        self.manifest = load_manifest(self.records_dir)
        root = dataroot if dataroot is not None else self.manifest.dataroot
        self.dataroot = Path(root) if root else None

    def tokens(self, split: str) -> list[str]:
        return self.manifest.tokens(split)

    def path(self, token: str) -> Path:
        return record_path(self.records_dir, token)

    def has(self, token: str) -> bool:
        """Whether the folder holds a record of `token` (a token that is no plain file name, '../x', names none)."""
        return token_problem(token) is None and self.path(token).is_file()

    def load(self, token: str) -> SceneRecord:
        return load_record(self.path(token))

    def image_path(self, record: SceneRecord, cam: int) -> Path:
        """Absolute path of camera `cam`'s image of `record`."""
        p = Path(record.image_paths[cam])
        if p.is_absolute():
            return p
        if self.dataroot is None:
            raise RecordFormatError(
                f"{self.path(record.sample_token)}: image path {p} is relative but the manifest has no dataroot"
            )
        return self.dataroot / p
