"""`RecordDataset`: one records folder split -> per-sample `SampleItem`s (unbatched tensors, padded with masks).

Frame l of L = queue_length + 1 is the current keyframe at l = -1 and previous keyframes of the same scene
before it (oldest first); where the scene has no such keyframe the frame is invalid (`frame_valid` False,
zero images, the current frame's calibration, identity `frame_to_t0`). Images are resized to
`cfg.image_size` with the intrinsics scaled to match, ImageNet-normalised, photometrically augmented only
for training. GT agents and map polylines are padded to `cfg.max_agents` / `cfg.max_map` (the nearest are
kept when there are more). `vad.data.collate.collate` stacks items into a `vad.data.sample.Sample`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor
from torch.utils.data import DataLoader, Dataset, Sampler

from vad.conventions import BOX_DIM, MAP_POINTS, T_FUTURE
from vad.data.augment import build_augment
from vad.data.config import DataConfig
from vad.data.images import ImagePipeline
from vad.data.manifest import RecordStore
from vad.data.projection import ego_to_image, scale_intrinsics
from vad.data.record import SceneRecord


@dataclass
class SampleItem:
    """One sample before batching; shapes as in vad.data.sample without the leading B."""

    token: str
    images: Tensor  # (L, N, 3, H, W) float32 normalised
    intrinsics: Tensor  # (L, N, 3, 3) [px] of the resized images
    cam_to_ego: Tensor  # (L, N, 4, 4)
    ego_to_img: Tensor  # (L, N, 4, 4)
    frame_to_t0: Tensor  # (L, 4, 4)
    frame_valid: Tensor  # (L,) bool
    ego_status: Tensor  # (5,)
    command: Tensor  # () long
    ego_history: Tensor  # (T_h, 2) [m]
    ego_history_mask: Tensor  # (T_h,) bool
    boxes: Tensor  # (A, 9)
    labels: Tensor  # (A,) long
    agent_mask: Tensor  # (A,) bool
    agent_future: Tensor  # (A, T_f, 2) [m]
    agent_future_mask: Tensor  # (A, T_f) bool
    map_points: Tensor  # (M, P, 2) [m]
    map_labels: Tensor  # (M,) long
    map_mask: Tensor  # (M,) bool
    ego_future: Tensor  # (T_f, 2) [m]
    ego_future_mask: Tensor  # (T_f,) bool


class RecordDataset(Dataset):
    """Samples of one split of a records folder, in the manifest's (scene) order."""

    def __init__(
        self,
        records_dir: str | os.PathLike,
        split: str,
        cfg: DataConfig,
        train: bool,
        dataroot: str | os.PathLike | None = None,
    ):
        self.store = RecordStore(records_dir, dataroot)
        self.tokens = self.store.tokens(split)
        self.cfg = cfg
        self.train = train
        self.images = ImagePipeline(cfg, build_augment(cfg, train))

    def __len__(self) -> int:
        return len(self.tokens)

    def __getitem__(self, index: int) -> SampleItem:
        cfg = self.cfg
        rec = self.store.load(self.tokens[index])
        frames: list[SceneRecord | None] = [rec]
        for _ in range(cfg.queue_length):
            prev = frames[0]
            frames.insert(0, self.store.load(prev.prev_token) if prev is not None and prev.prev_token else None)
        w, h = cfg.image_size
        n = len(rec.camera_names)
        images = torch.zeros(len(frames), n, 3, h, w)
        intr = np.zeros((len(frames), n, 3, 3))
        c2e = np.zeros((len(frames), n, 4, 4))
        f2t0 = np.tile(np.eye(4), (len(frames), 1, 1))
        valid = np.zeros(len(frames), dtype=bool)
        g2e_t0 = np.linalg.inv(rec.ego_to_global)
        for fi, fr in enumerate(frames):
            src = fr if fr is not None and len(fr.camera_names) == n else rec
            sizes = src.image_sizes.astype(np.float64)  # (N, 2) stored (W, H)
            for c in range(n):
                intr[fi, c] = scale_intrinsics(src.intrinsics[c], w / sizes[c, 0], h / sizes[c, 1])
            c2e[fi] = src.cam_to_ego
            if src is fr:
                valid[fi] = True
                f2t0[fi] = g2e_t0 @ fr.ego_to_global
                if n:
                    images[fi] = self.images([self.store.image_path(fr, c) for c in range(n)])
        e2i = ego_to_image(intr, c2e) if n else np.zeros((len(frames), 0, 4, 4))

        a_idx = _nearest(np.linalg.norm(rec.boxes[:, :2], axis=1), cfg.max_agents)
        m_idx = _nearest(np.linalg.norm(rec.map_points, axis=2).min(axis=1, initial=np.inf), cfg.max_map)
        return SampleItem(
            token=rec.sample_token,
            images=images,
            intrinsics=_f(intr),
            cam_to_ego=_f(c2e),
            ego_to_img=_f(e2i),
            frame_to_t0=_f(f2t0),
            frame_valid=torch.from_numpy(valid),
            ego_status=_f(rec.ego_status),
            command=torch.tensor(rec.command, dtype=torch.long),
            ego_history=_f(rec.ego_history),
            ego_history_mask=torch.from_numpy(rec.ego_history_mask.copy()),
            boxes=_pad(rec.boxes[a_idx], cfg.max_agents, (BOX_DIM,)),
            labels=_pad(rec.labels[a_idx], cfg.max_agents, ()).long(),
            agent_mask=_mask(len(a_idx), cfg.max_agents),
            agent_future=_pad(rec.agent_future[a_idx], cfg.max_agents, (T_FUTURE, 2)),
            agent_future_mask=_pad(rec.agent_future_mask[a_idx], cfg.max_agents, (T_FUTURE,)).bool(),
            map_points=_pad(rec.map_points[m_idx], cfg.max_map, (MAP_POINTS, 2)),
            map_labels=_pad(rec.map_labels[m_idx], cfg.max_map, ()).long(),
            map_mask=_mask(len(m_idx), cfg.max_map),
            ego_future=_f(rec.ego_future),
            ego_future_mask=torch.from_numpy(rec.ego_future_mask.copy()),
        )


def _nearest(dist: np.ndarray, cap: int) -> np.ndarray:
    """Indices of at most `cap` entries, nearest first when there are more, in stored order otherwise."""
    if len(dist) <= cap:
        return np.arange(len(dist))
    return np.sort(np.argsort(dist, kind="stable")[:cap])


def _f(a: np.ndarray) -> Tensor:
    return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))


def _pad(a: np.ndarray, cap: int, tail: tuple[int, ...]) -> Tensor:
    out = np.zeros((cap,) + tail, dtype=np.float32 if a.dtype.kind == "f" else a.dtype)
    out[: len(a)] = a
    return torch.from_numpy(out)


def _mask(n: int, cap: int) -> Tensor:
    m = torch.zeros(cap, dtype=torch.bool)
    m[:n] = True
    return m


def build_dataloader(
    dataset: RecordDataset,
    cfg: DataConfig,
    batch_size: int,
    sampler: Sampler | None = None,
    shuffle: bool | None = None,
    drop_last: bool = False,
) -> DataLoader:
    """A DataLoader yielding `Sample`s; pass `sampler` (e.g. a DistributedSampler) to control the order.

    Without a sampler, training datasets are shuffled unless `shuffle` says otherwise.
    """
    from vad.data.collate import collate

    if sampler is not None and shuffle:
        raise ValueError("build_dataloader: give either a sampler or shuffle=True, not both")
    if shuffle is None:
        shuffle = sampler is None and dataset.train
    return DataLoader(
        dataset,
        batch_size=batch_size,
        sampler=sampler,
        shuffle=shuffle,
        drop_last=drop_last,
        num_workers=cfg.num_workers,
        collate_fn=collate,
        pin_memory=torch.cuda.is_available(),
        persistent_workers=cfg.num_workers > 0,
    )
