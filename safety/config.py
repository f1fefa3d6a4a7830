"""Settings of the safety filter. Pure dataclass: `safety` never imports torch or `vad`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class FilterConfig:
    backend: Literal["qp", "nlp"] = "qp"
