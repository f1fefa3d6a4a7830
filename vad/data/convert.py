"""`convert_dataset`: a nuScenes-format dataset -> a records folder (manifest + one record per keyframe).

Everything is written into a temporary sibling folder that is renamed to its final name only when the
manifest is complete, so an interrupted run never leaves a folder that looks finished.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import asdict
from pathlib import Path

from vad.data.keyframe import ConvertOptions, KeyframeConverter
from vad.data.manifest import MANIFEST_NAME, Manifest, save_manifest
from vad.data.nuscenes_source import OpenDataset, open_dataset
from vad.data.record import record_path, save_record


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
    """Convert every keyframe of the chosen splits; returns the manifest written to OUT/manifest.json."""
    out = Path(out)
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out}: already exists (pass overwrite=True / --overwrite to replace it)")
    ds = open_dataset(dataroot, version, splits)
    return write_records(ds, out, options, progress=progress, max_scenes=max_scenes)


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

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    start = time.perf_counter()
    try:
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
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return manifest


def _replace_dir(tmp: Path, out: Path) -> None:
    """Move the finished folder `tmp` to `out`, replacing an earlier records folder only after success."""
    assert (tmp / MANIFEST_NAME).is_file()
    if not out.exists():
        os.replace(tmp, out)
        return
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    os.replace(out, old)
    os.replace(tmp, out)
    shutil.rmtree(old, ignore_errors=True)
