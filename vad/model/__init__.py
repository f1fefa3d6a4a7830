"""The VAD network (`build_model`, `VAD`) and its contract with everything after it (`Prediction`).

`build_model` and `VAD` are loaded on first use, so importing `vad.model.prediction` stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["VAD", "build_model"]


def __getattr__(name: str) -> Any:
    if name == "build_model":
        from vad.model.build import build_model

        return build_model
    if name == "VAD":
        from vad.model.vad import VAD

        return VAD
    raise AttributeError(f"module 'vad.model' has no attribute {name!r}")
