"""Writing the report's files atomically (temporary name, then rename): text, JSON, and the per-sample CSV."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any


def write_text(path: str | os.PathLike, text: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _json_safe(value: Any) -> Any:
    """NaN / inf -> None, recursively (the JSON has no NaN; every None has a reason under "na")."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_json(path: str | os.PathLike, data: Any) -> Path:
    return write_text(path, json.dumps(_json_safe(data), indent=1, allow_nan=False) + "\n")


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return value


def write_rows_csv(path: str | os.PathLike, rows: list[dict[str, Any]], first: tuple[str, ...] = ()) -> Path:
    """One CSV line per row; columns: `first`, then every other key in first-seen order; NaN is empty."""
    columns = list(dict.fromkeys([*first, *(k for r in rows for k in r)]))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: _cell(r.get(k, "")) for k in columns})
    return write_text(path, buf.getvalue())
