"""`convert_dataset`: a nuScenes-format dataset -> a records folder (manifest + one record per keyframe).

The output is checked before any work and written into a temporary sibling folder renamed to its final
name only when the manifest is complete (vad.data.records_output), so an interrupted run never leaves a
folder that looks finished and never replaces anything but an earlier records folder or an empty one.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict
from pathlib import Path

from vad.data.keyframe import ConvertOptions, KeyframeConverter
from vad.data.manifest import Manifest, save_manifest
from vad.data.nuscenes_source import TABLES, DatasetError, OpenDataset, open_dataset
from vad.data.record import RecordFormatError, record_path, save_record, token_problem
from vad.data.records_output import OutputFolderError, records_out_problem, staged_records


def scene_sample_tokens(nusc, scene_token: str) -> list[str]:
    """Keyframe tokens of one scene in time order (following the `next` links)."""
    scene = nusc.get("scene", scene_token)
    tokens, tok = [], scene["first_sample_token"]
    while tok:
        tokens.append(tok)
        tok = nusc.get("sample", tok)["next"]
    return tokens


def convert_dataset(
    dataroot: str | os.PathLike,
    version: str,
    out: str | os.PathLike,
    splits: list[str] | None = None,
    options: ConvertOptions = ConvertOptions(),
    overwrite: bool = False,
    progress: bool = True,
    max_scenes: int | None = None,
) -> Manifest:
    """Convert every keyframe of the chosen splits; returns the manifest written to OUT/manifest.json.

    OutputFolderError (before any work) where `out` cannot be written (`records_out_problem`)."""
    problem = records_out_problem(out, overwrite, inputs=[dataroot])
    if problem:
        raise OutputFolderError(problem)
    if max_scenes is not None and max_scenes < 1:
        raise ValueError(f"max_scenes must be >= 1 (or None for all), got {max_scenes}")
    try:
        ds = open_dataset(dataroot, version, splits)
    except DatasetError as e:
        if isinstance(e.__cause__, json.JSONDecodeError):  # name the table the devkit could not parse
            broken = broken_table(Path(dataroot) / version)
            if broken:
                raise DatasetError(broken) from e
        raise
    return write_records(ds, Path(out).resolve(), options, progress=progress, max_scenes=max_scenes)


def broken_table(table_dir: Path) -> str | None:
    """'<file>: not valid JSON (...)' for the first table of `table_dir` that does not parse, else None.

    Called only after the devkit failed on a JSONDecodeError (it does not name the file), so the tables,
    gigabytes for v1.0-trainval, are not parsed twice on every conversion."""
    for t in TABLES:
        path = table_dir / f"{t}.json"
        try:
            json.loads(path.read_bytes())
        except (OSError, ValueError) as e:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
            return f"{path}: table '{t}' is not valid JSON ({e})"
    return None


def write_records(
    ds: OpenDataset,
    out: Path,
    options: ConvertOptions = ConvertOptions(),
    progress: bool = True,
    max_scenes: int | None = None,
) -> Manifest:
    from tqdm import tqdm

    converter = KeyframeConverter(ds, options)
    split_scenes = {s: (ts if max_scenes is None else ts[:max_scenes]) for s, ts in ds.splits.items()}
    split_tokens = {s: [t for sc in ts for t in scene_sample_tokens(ds.nusc, sc)] for s, ts in split_scenes.items()}
    total = sum(len(v) for v in split_tokens.values())
    bad = next((t for ts in split_tokens.values() for t in ts if token_problem(t)), None)
    if bad is not None:  # before any work: the token names the record's file
        raise RecordFormatError(f"{Path(ds.nusc.table_root) / 'sample.json'}: field 'token' {token_problem(bad)}")

    start = time.perf_counter()
    with staged_records(out) as tmp:
        with tqdm(total=total, desc="convert", unit="rec", disable=not progress) as bar:
            for tokens in split_tokens.values():
                for tok in tokens:
                    save_record(record_path(tmp, tok), converter.convert(tok))
                    bar.update(1)
        manifest = Manifest(
            source="nuscenes",
            version=ds.version,
            dataroot=str(Path(ds.dataroot).resolve()) if options.images else "",
            splits=split_tokens,
            counts={s: len(v) for s, v in split_tokens.items()},
            extra={
                "options": asdict(options),
                "scenes": {s: [ds.nusc.get("scene", t)["name"] for t in ts] for s, ts in split_scenes.items()},
                "seconds": round(time.perf_counter() - start, 3),
            },
        )
        save_manifest(tmp, manifest)
    return manifest
