"""The contract between data and model: `Sample(inputs, targets)`, batched tensors with masks.

The model sees `Inputs` only; `Targets` (ground truth) are kept out of its reach and go to the losses and
the metrics. All geometry is in the t0 ego frame (x forward, y left, z up; rear-axle origin), SI units.
Shapes below are batched: B samples, L = queue_length + 1 frames (index -1 is the current keyframe t0,
earlier indices are previous keyframes, oldest first), N cameras, A agent slots, M map slots, P points.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch
from torch import Tensor


@dataclass
class Inputs:
    images: Tensor  # (B, L, N, 3, H, W) float32, normalised (ImageNet mean/std)
    intrinsics: Tensor  # (B, L, N, 3, 3) [px] of the resized images
    cam_to_ego: Tensor  # (B, L, N, 4, 4) camera frame -> that frame's own ego frame
    ego_to_img: Tensor  # (B, L, N, 4, 4) that frame's ego frame -> homogeneous resized-image pixels
    frame_to_t0: Tensor  # (B, L, 4, 4) ego frame of frame l -> the t0 ego frame (identity at l = -1)
    frame_valid: Tensor  # (B, L) bool, False where the scene has no such earlier keyframe
    ego_status: Tensor  # (B, 5) see vad.conventions.EgoStatus; the model uses it only if configured
    command: Tensor  # (B,) long, vad.conventions.Command
    ego_history: Tensor  # (B, T_h, 2) [m] past rear-axle positions at t = -T_h..-1 (for baselines)
    ego_history_mask: Tensor  # (B, T_h) bool

    def to(self, device: torch.device | str) -> Inputs:
        return Inputs(**{f.name: getattr(self, f.name).to(device) for f in fields(self)})


@dataclass
class Targets:
    boxes: Tensor  # (B, A, 9) see vad.conventions.Box
    labels: Tensor  # (B, A) long, index into DETECTION_CLASSES
    agent_mask: Tensor  # (B, A) bool
    agent_future: Tensor  # (B, A, T_f, 2) [m] box-centre positions at t = 1..T_f (absolute, t0 frame)
    agent_future_mask: Tensor  # (B, A, T_f) bool
    map_points: Tensor  # (B, M, P, 2) [m]
    map_labels: Tensor  # (B, M) long, vad.conventions.MapClass
    map_mask: Tensor  # (B, M) bool
    ego_future: Tensor  # (B, T_f, 2) [m] rear-axle positions at t = 1..T_f (absolute, t0 frame)
    ego_future_mask: Tensor  # (B, T_f) bool

    def to(self, device: torch.device | str) -> Targets:
        return Targets(**{f.name: getattr(self, f.name).to(device) for f in fields(self)})


@dataclass
class Sample:
    inputs: Inputs
    targets: Targets
    tokens: list[str]  # (B,) sample tokens, for joining predictions with records

    def to(self, device: torch.device | str) -> Sample:
        return Sample(self.inputs.to(device), self.targets.to(device), self.tokens)
