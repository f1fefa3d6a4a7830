"""Reading JSON-lines files (predictions, scenes, filtered plans): one object per non-empty line."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from safety.scene_io import json_error


def json_lines(path: Path, error: type[Exception] = ValueError) -> Iterator[tuple[int, dict[str, Any]]]:
    """(line number, object) per non-empty line; `error` (naming the file and line) on anything else."""
    if path.is_dir():
        raise error(f"{path}: is a folder, not a file")
    if not path.is_file():
        raise error(f"{path}: no such file")
    with path.open("rb") as f:  # lines decoded one by one, so that bad UTF-8 names its line
        for n, raw in enumerate(f, start=1):
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as e:
                raise error(f"{path}:{n}: not UTF-8 text ({e})") from e
            if not text.strip():
                continue
            try:
                d = json.loads(text)
            except json.JSONDecodeError as e:
                raise error(f"{path}:{n}: {json_error(e, text)}") from e
            except (ValueError, RecursionError) as e:  # numbers beyond the parser's limits, deep nesting
                raise error(f"{path}:{n}: not readable JSON: {type(e).__name__}: {str(e)[:120]}") from e
            if not isinstance(d, dict):
                raise error(f"{path}:{n}: expected a JSON object")
            yield n, d
