"""`collate`: a list of `SampleItem`s -> one batched `vad.data.sample.Sample` (stacked along a new B axis)."""

from __future__ import annotations

from dataclasses import fields

import torch

from vad.data.dataset import SampleItem
from vad.data.sample import Inputs, Sample, Targets

_INPUT_FIELDS = [f.name for f in fields(Inputs)]
_TARGET_FIELDS = [f.name for f in fields(Targets)]


def collate(items: list[SampleItem]) -> Sample:
    """Stack items; all must share L, N and the image size (they do within one DataConfig)."""
    if not items:
        raise ValueError("collate: empty batch")
    cams = {tuple(it.images.shape) for it in items}
    if len(cams) != 1:
        raise ValueError(f"collate: samples differ in (L, N, 3, H, W): {sorted(cams)}; one camera rig per batch")
    stack = lambda name: torch.stack([getattr(it, name) for it in items])  # noqa: E731
    return Sample(
        inputs=Inputs(**{name: stack(name) for name in _INPUT_FIELDS}),
        targets=Targets(**{name: stack(name) for name in _TARGET_FIELDS}),
        tokens=[it.token for it in items],
    )
