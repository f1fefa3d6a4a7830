"""A deterministic, resumable, distributed sampler.

Epoch e visits a permutation drawn from (seed, e); rank r of W takes every W-th index starting at r, so one
global batch of W processes x b samples is exactly the batch of one process with W*b samples. `skip` drops
the first batches of an epoch, so a resumed run sees the same samples as an uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler


class ResumableSampler(Sampler[int]):
    def __init__(self, num_samples: int, seed: int, rank: int = 0, world_size: int = 1, shuffle: bool = True,
                 batch_size: int = 1) -> None:
        if num_samples < 1:
            raise ValueError("ResumableSampler: the dataset is empty")
        self.num_samples = num_samples
        self.seed = seed
        self.rank = rank
        self.world_size = world_size
        self.shuffle = shuffle
        self.batch_size = batch_size
        self.epoch = 0
        self.skip_batches = 0

    @property
    def batches_per_epoch(self) -> int:
        """Full global batches per epoch (the remainder is dropped so every rank steps together)."""
        return max(self.num_samples // (self.batch_size * self.world_size), 1)

    def set_epoch(self, epoch: int, skip_batches: int = 0) -> None:
        self.epoch = epoch
        self.skip_batches = skip_batches

    def _order(self) -> np.ndarray:
        if self.shuffle:
            order = np.random.default_rng([self.seed, self.epoch]).permutation(self.num_samples)
        else:
            order = np.arange(self.num_samples)
        need = self.batches_per_epoch * self.batch_size * self.world_size
        if need > len(order):  # fewer samples than one global batch: wrap around
            order = np.resize(order, need)
        return order[:need]

    def __iter__(self) -> Iterator[int]:
        order = self._order()
        per_rank = order.reshape(-1, self.world_size)[:, self.rank]  # interleaved: global batch = W*b
        start = self.skip_batches * self.batch_size
        return iter(per_rank[start:].tolist())

    def __len__(self) -> int:
        return (self.batches_per_epoch - self.skip_batches) * self.batch_size
