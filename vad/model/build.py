"""`build_model(cfg) -> VAD`: the plain factory (validates the config; errors list the valid choices)."""

from __future__ import annotations

from vad.config import Config
from vad.conventions import MAP_POINTS
from vad.model.config import BACKBONES
from vad.model.vad import VAD


def build_model(cfg: Config) -> VAD:
    m = cfg.model
    if m.backbone not in BACKBONES:
        raise ValueError(f"unknown model.backbone {m.backbone!r}; valid choices: {', '.join(BACKBONES)}")
    if m.map_points != MAP_POINTS:
        raise ValueError(f"model.map_points = {m.map_points}, but the data carries {MAP_POINTS} points per polyline")
    return VAD(m)
