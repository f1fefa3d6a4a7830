"""Train/val split definitions: the official nuScenes splits, or a custom version's own split file."""

from __future__ import annotations

import json
from pathlib import Path

# A dataset of any other version "v1.0-<name>" (the synthetic world's default is "v1.0-synth") defines its own
# splits in DATAROOT/<version>/splits.json: {"train": [scene names], "val": [...]}, as `vad data synth` writes.
SPLIT_FILE = "splits.json"
CUSTOM_VERSION_PATTERN = r"v1\.0-[A-Za-z0-9_.-]+"
# official split names per real version: our split name -> nuscenes.utils.splits name
_OFFICIAL = {
    "v1.0-mini": {"train": "mini_train", "val": "mini_val"},
    "v1.0-trainval": {"train": "train", "val": "val"},
    "v1.0-test": {"test": "test"},
}


def scene_splits(dataroot: Path, version: str, scene_names: list[str]) -> dict[str, list[str]]:
    """Split name -> names of the dataset's scenes in that split (split-file order)."""
    present = set(scene_names)
    if version in _OFFICIAL:
        from nuscenes.utils.splits import create_splits_scenes

        official = create_splits_scenes()
        return {ours: [n for n in official[theirs] if n in present] for ours, theirs in _OFFICIAL[version].items()}
    return _split_file(Path(dataroot) / version / SPLIT_FILE, present)


def _split_file(path: Path, present: set[str]) -> dict[str, list[str]]:
    from vad.data.nuscenes_source import DatasetError

    if not path.is_file():
        raise DatasetError(f"{path}: split definition missing (a dataset of a custom version defines its splits)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DatasetError(f"{path}: split definition is not valid JSON ({e})") from e
    if not isinstance(data, dict) or not all(
        isinstance(v, list) and all(isinstance(n, str) for n in v) for v in data.values()
    ):
        raise DatasetError(f"{path}: split definition must map split names to lists of scene names")
    missing = sorted({n for v in data.values() for n in v} - present)
    if missing:
        raise DatasetError(f"{path}: scenes {missing[:5]} listed in the split are not in the scene table")
    return {k: list(v) for k, v in data.items()}
