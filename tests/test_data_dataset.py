"""RecordDataset / collate / build_dataloader on records converted from the tiny dataset."""

import data_tiny_nuscenes as tiny
import pytest
import torch

from vad.data.config import DataConfig
from vad.data.convert import convert_dataset
from vad.data.dataset import RecordDataset, build_dataloader

CFG = DataConfig(image_size=(80, 48), queue_length=1, max_agents=5, max_map=6)


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    torch.set_num_threads(1)
    root = tiny.write_tiny_dataset(tmp_path_factory.mktemp("tiny"))
    out = tmp_path_factory.mktemp("rec") / "records"
    convert_dataset(root, tiny.VERSION, out, progress=False)
    return out


def _batch(records, cfg=CFG, train=False, batch_size=2):
    ds = RecordDataset(records, "train", cfg, train=train)
    return next(iter(build_dataloader(ds, cfg, batch_size=batch_size, shuffle=False)))


def test_shapes_follow_the_sample_contract(records):
    s = _batch(records)
    B, L, N, (W, H) = 2, CFG.queue_length + 1, 6, CFG.image_size
    i, t = s.inputs, s.targets
    assert i.images.shape == (B, L, N, 3, H, W) and i.images.dtype == torch.float32
    assert i.intrinsics.shape == (B, L, N, 3, 3) and i.ego_to_img.shape == (B, L, N, 4, 4)
    assert i.frame_to_t0.shape == (B, L, 4, 4) and i.frame_valid.dtype == torch.bool
    assert i.ego_status.shape == (B, 5) and i.command.dtype == torch.long
    assert i.ego_history.shape == (B, 4, 2) and i.ego_history_mask.shape == (B, 4)
    assert t.boxes.shape == (B, CFG.max_agents, 9) and t.agent_future.shape == (B, CFG.max_agents, 6, 2)
    assert t.map_points.shape == (B, CFG.max_map, 20, 2) and t.map_mask.shape == (B, CFG.max_map)
    assert t.ego_future.shape == (B, 6, 2) and s.tokens == ["s00", "s01"]


def test_temporal_queue_and_frame_transforms(records):
    s = _batch(records)
    assert s.inputs.frame_valid.tolist() == [[False, True], [True, True]]  # s00 starts the scene
    assert torch.equal(s.inputs.frame_to_t0[0, 0], torch.eye(4))
    torch.testing.assert_close(s.inputs.frame_to_t0[1, 0, :2, 3], torch.tensor([-2.5, 0.0]), atol=1e-5, rtol=0)
    assert s.inputs.images[0, 0].abs().sum() == 0  # no images for the missing frame
    torch.testing.assert_close(s.inputs.frame_to_t0[:, -1], torch.eye(4).expand(2, 4, 4))


def test_ego_to_img_projects_the_car_onto_the_front_image_centre_column(records):
    s = _batch(records)
    e2i = s.inputs.ego_to_img[0, -1, 0].double()  # s00, current frame, CAM_FRONT
    p = e2i @ torch.tensor([10.0, 0.0, 0.8, 1.0], dtype=torch.float64)  # the car's centre
    u, v = (p[:2] / p[2]).tolist()
    f = 100.0 * CFG.image_size[0] / tiny.IMG_W
    fy = 100.0 * CFG.image_size[1] / tiny.IMG_H
    assert u == pytest.approx(CFG.image_size[0] / 2, abs=1e-3)
    assert v == pytest.approx(CFG.image_size[1] / 2 + fy * (1.5 - 0.8) / 8.0, abs=1e-3)
    assert s.inputs.intrinsics[0, -1, 0, 0, 0].item() == pytest.approx(f)
    k4 = torch.eye(4, dtype=torch.float64)
    k4[:3, :3] = s.inputs.intrinsics[0, -1, 0].double()
    torch.testing.assert_close(e2i, k4 @ torch.linalg.inv(s.inputs.cam_to_ego[0, -1, 0].double()), atol=1e-4, rtol=1e-5)


def test_normalisation_and_augmentation_only_for_training(records):
    plain = _batch(records).inputs.images[1, -1]
    grey = torch.tensor(120 / 255.0)
    expected = (grey - torch.tensor(CFG.image_mean)) / torch.tensor(CFG.image_std)
    torch.testing.assert_close(plain.mean(dim=(0, 2, 3)), expected, atol=2e-2, rtol=0)
    torch.manual_seed(0)
    aug = _batch(records, train=True, batch_size=2)
    assert not torch.allclose(aug.inputs.images[:, -1], _batch(records).inputs.images[:, -1])
    noaug = _batch(records, cfg=DataConfig(**{**vars(CFG), "augment": False}), train=True)
    torch.testing.assert_close(noaug.inputs.images, _batch(records).inputs.images)


def test_padding_keeps_the_nearest(records):
    cfg = DataConfig(**{**vars(CFG), "max_agents": 1, "max_map": 1})
    s = _batch(records, cfg=cfg)
    assert s.targets.agent_mask[0].tolist() == [True]
    torch.testing.assert_close(s.targets.boxes[0, 0, :2], torch.tensor([8.0, 2.0]))  # the cone (8.2 m) not the car (10 m)
    assert s.targets.map_labels[0, 0].item() == 0  # the divider through the ego
    s = _batch(records)
    assert s.targets.agent_mask[0].tolist() == [True, True, False, False, False]
    assert (s.targets.boxes[0, 2:] == 0).all()


def test_queue_length_zero_and_records_without_images(records, tmp_path):
    from vad.data.keyframe import ConvertOptions

    cfg = DataConfig(**{**vars(CFG), "queue_length": 0})
    assert _batch(records, cfg=cfg).inputs.images.shape[1] == 1
    root = tiny.write_tiny_dataset(tmp_path / "ds", images=False)
    convert_dataset(root, tiny.VERSION, tmp_path / "r", options=ConvertOptions(images=False), progress=False)
    s = _batch(tmp_path / "r")
    assert s.inputs.images.shape == (2, 2, 0, 3, 48, 80) and s.targets.agent_mask.any()


def test_dataloader_accepts_a_distributed_sampler(records):
    from torch.utils.data.distributed import DistributedSampler

    ds = RecordDataset(records, "train", CFG, train=False)
    sampler = DistributedSampler(ds, num_replicas=2, rank=1, shuffle=False)
    tokens = [t for b in build_dataloader(ds, CFG, batch_size=4, sampler=sampler) for t in b.tokens]
    assert tokens == ds.tokens[1::2]
    with pytest.raises(ValueError, match="either a sampler or shuffle"):
        build_dataloader(ds, CFG, batch_size=1, sampler=sampler, shuffle=True)


def test_unknown_split_and_other_format_version(records, tmp_path):
    import json
    import shutil

    with pytest.raises(KeyError, match="unknown split 'test'"):
        RecordDataset(records, "test", CFG, train=False)
    copy = tmp_path / "old"
    shutil.copytree(records, copy)
    m = json.loads((copy / "manifest.json").read_text())
    m["format_version"] = 0
    (copy / "manifest.json").write_text(json.dumps(m))
    from vad.data.record import RecordFormatError

    with pytest.raises(RecordFormatError, match="manifest.json: records format version 0"):
        RecordDataset(copy, "train", CFG, train=False)
