"""Deterministic nuScenes-style tokens (32 lowercase hex digits) derived from a seed and a name."""

from __future__ import annotations

import hashlib


def make_token(*parts: object) -> str:
    """The same parts always give the same token; different parts give different ones (md5 of the parts)."""
    return hashlib.md5("/".join(str(p) for p in parts).encode()).hexdigest()
