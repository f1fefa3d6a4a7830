"""Photometric augmentation: identity at zero strength, values kept in [0, 1], hue shift keeps luma."""

import dataclasses

import torch

from vad.data.augment import _RGB_TO_YIQ, Photometric, build_augment
from vad.data.config import DataConfig


def test_zero_strength_is_identity_and_only_training_augments():
    cfg = dataclasses.replace(DataConfig(), brightness=0.0, contrast=0.0, saturation=0.0, hue=0.0)
    x = torch.rand(3, 8, 12, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(Photometric(cfg)(x.clone()), x)
    assert build_augment(DataConfig(), train=False) is None
    assert build_augment(dataclasses.replace(DataConfig(), augment=False), train=True) is None
    assert isinstance(build_augment(DataConfig(), train=True), Photometric)


def test_output_in_unit_range_and_varies():
    torch.manual_seed(0)
    aug = Photometric(DataConfig())
    x = torch.rand(3, 16, 16)
    outs = [aug(x.clone()) for _ in range(4)]
    assert all(o.min() >= 0 and o.max() <= 1 for o in outs)
    assert not torch.allclose(outs[0], outs[1])


def test_hue_shift_keeps_luma_of_unclipped_colours():
    torch.manual_seed(1)
    cfg = dataclasses.replace(DataConfig(), brightness=0.0, contrast=0.0, saturation=0.0, hue=0.05)
    x = 0.4 + 0.2 * torch.rand(3, 6, 6)  # mid-range colours: a small rotation never clips
    y = Photometric(cfg)(x.clone())
    luma = lambda im: torch.einsum("j,jhw->hw", _RGB_TO_YIQ[0], im)  # noqa: E731
    torch.testing.assert_close(luma(y), luma(x), atol=1e-5, rtol=0)
    assert not torch.allclose(x, y)


def test_data_config_rejects_bad_values():
    import pytest

    for bad in ({"queue_length": -1}, {"image_size": (8, 8)}, {"max_map": 0}, {"hue": 0.7}, {"image_std": (1.0, 0.0, 1.0)}):
        with pytest.raises(ValueError, match="data."):
            dataclasses.replace(DataConfig(), **bad)


def test_matches_torchvision_colour_ops_where_nothing_clips():
    import torchvision.transforms.functional as F

    from vad.data.augment import adjust

    x = 0.35 + 0.3 * torch.rand(3, 10, 14, generator=torch.Generator().manual_seed(2))
    ours = adjust(x, brightness=1.1, contrast=0.8, saturation=1.2, hue_rad=0.0)
    ref = F.adjust_saturation(F.adjust_contrast(F.adjust_brightness(x, 1.1), 0.8), 1.2)
    torch.testing.assert_close(ours, ref, atol=1e-5, rtol=0)
