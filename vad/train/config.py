"""Optimiser, schedule, run-length and bookkeeping settings of `vad train` (the paper's defaults)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class TrainConfig:
    batch_size: int = 1  # per process
    lr: float = 2e-4  # AdamW, the paper's
    weight_decay: float = 0.01
    adam_eps: float = 1e-8  # AdamW epsilon (PyTorch's default)
    backbone_lr_mult: float = 0.1  # image backbone learns 10x slower, as the paper
    grad_clip: float = 35.0  # max grad norm
    warmup_steps: int = 500  # linear warmup from lr * warmup_ratio
    warmup_ratio: float = 1.0 / 3.0
    min_lr_ratio: float = 1e-3  # cosine floor, as a fraction of lr
    warmup_fraction: float = 0.05  # warmup share of the run when it is bounded by time alone
    steps: int = 0  # optimizer-step budget; 0 = use `epochs`
    epochs: int = 1
    time_budget_s: float = 0.0  # [s] stop cleanly after this much training time (0 = no limit); with
    # steps = epochs = 0 the lr schedule then runs on the elapsed fraction of the budget instead of steps
    amp: Literal["auto", "bf16", "none"] = "auto"  # auto = bf16 autocast on CUDA, none on CPU
    ckpt_every: int = 500  # [steps] checkpoint interval (and always at the end)
    keep_checkpoints: int = 2  # step checkpoints kept besides last.pt / best.pt
    val_every: int = 0  # [steps] periodic validation (0 = only at the end)
    val_max_samples: int = 200  # cap on validation samples per evaluation
    log_every: int = 10  # [steps] TensorBoard / progress-bar refresh
    split: str = "train"
    subset: int = 0  # train on the first N samples of the split only (0 = all): overfit checks, debugging
    val_split: str = "val"

    def __post_init__(self) -> None:
        if self.batch_size < 1:
            raise ValueError(f"train.batch_size must be >= 1, got {self.batch_size}")
        if self.steps < 0 or self.epochs < 0:
            raise ValueError("train.steps and train.epochs must be >= 0")
        if self.keep_checkpoints < 0:
            raise ValueError(f"train.keep_checkpoints must be >= 0, got {self.keep_checkpoints}")
        if self.steps == 0 and self.epochs == 0 and self.time_budget_s <= 0:
            raise ValueError("set train.steps, train.epochs or train.time_budget_s")
