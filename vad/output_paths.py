"""Checks of a command's output path before its work: an output that cannot be written is found at once,
not at the final rename after minutes of work."""

from __future__ import annotations

from pathlib import Path


def output_problem(flag: str, path: str | Path, folder: bool = False) -> str | None:
    """Why `path` (given with `flag`) cannot become the output folder (`folder`) or file, or None."""
    path = Path(path)
    if path.exists() and path.is_dir() != folder:
        want, found = ("folder", "file") if folder else ("file", "folder")
        return f"{flag} {path}: is a {found}; give the path of the output {want}"
    above = next((p for p in path.parents if p.exists()), None)
    if above is not None and not above.is_dir():
        return f"{flag} {path}: {above} is a file, not a folder"
    return None


def input_problem(flag: str, path: str | Path, inputs: dict[str, str | Path]) -> str | None:
    """Why writing the output file `path` (given with `flag`) would replace one of the command's input files
    (`inputs`: the flag that names each -> its path), the same file by name or through a link; None otherwise."""
    out = Path(path).resolve()
    for given_flag, given in inputs.items():
        if out == Path(given).resolve():
            return f"{flag} {path}: is the input {given_flag} {given}; choose another output file"
    return None
