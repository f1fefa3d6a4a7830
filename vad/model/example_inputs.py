"""Synthetic `Inputs` of the right shapes with a plausible six-camera ring (for shape tests, the model
summary and the benchmark): random images, real projection geometry, the ego driving straight ahead."""

from __future__ import annotations

import math

import torch

from vad.conventions import EGO_STATUS_DIM, T_HISTORY, Command
from vad.data.sample import Inputs

RING_YAWS_DEG = (0.0, -55.0, 55.0, 180.0, -110.0, 110.0)  # front, front-right, front-left, back, back-right, back-left


def camera_rig(width: int, height: int, cameras: int = 6, fov_deg: float = 70.0) -> tuple[torch.Tensor, ...]:
    """-> intrinsics (N, 3, 3) [px], cam_to_ego (N, 4, 4), ego_to_img (N, 4, 4) for cameras on a ring."""
    if not 1 <= cameras <= len(RING_YAWS_DEG):
        raise ValueError(f"camera_rig: cameras = {cameras}; choose 1..{len(RING_YAWS_DEG)}")
    f = 0.5 * width / math.tan(math.radians(fov_deg) / 2)
    k = torch.tensor([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])
    k4 = torch.eye(4)
    k4[:3, :3] = k
    intr, c2e, e2i = [], [], []
    for yaw_deg in RING_YAWS_DEG[:cameras]:
        yaw = math.radians(yaw_deg)
        fwd = torch.tensor([math.cos(yaw), math.sin(yaw), 0.0])  # camera z in the ego frame
        right = torch.tensor([math.sin(yaw), -math.cos(yaw), 0.0])  # camera x
        down = torch.tensor([0.0, 0.0, -1.0])  # camera y
        t = torch.eye(4)
        t[:3, :3] = torch.stack([right, down, fwd], 1)
        t[:3, 3] = torch.tensor([1.5, 0.0, 1.6]) + 0.5 * fwd
        intr.append(k)
        c2e.append(t)
        e2i.append(k4 @ torch.linalg.inv(t))
    return torch.stack(intr), torch.stack(c2e), torch.stack(e2i)


def example_inputs(
    batch: int, frames: int, image_size: tuple[int, int], cameras: int = 6, step_m: float = 4.0, seed: int = 0
) -> Inputs:
    """`Inputs` with L = `frames` keyframes of (W, H) = `image_size` images; earlier frames `step_m` behind."""
    w, h = image_size
    g = torch.Generator().manual_seed(seed)
    intr, c2e, e2i = camera_rig(w, h, cameras)
    rep = lambda x: x.expand(batch, frames, *x.shape).clone()  # noqa: E731
    frame_to_t0 = torch.eye(4).repeat(batch, frames, 1, 1)
    for i in range(frames):
        frame_to_t0[:, i, 0, 3] = -(frames - 1 - i) * step_m
    status = torch.zeros(batch, EGO_STATUS_DIM)
    status[:, 0] = step_m / 0.5
    return Inputs(
        images=torch.randn(batch, frames, cameras, 3, h, w, generator=g),
        intrinsics=rep(intr),
        cam_to_ego=rep(c2e),
        ego_to_img=rep(e2i),
        frame_to_t0=frame_to_t0,
        frame_valid=torch.ones(batch, frames, dtype=torch.bool),
        ego_status=status,
        command=torch.full((batch,), int(Command.STRAIGHT), dtype=torch.long),
        ego_history=torch.stack([torch.tensor([-(T_HISTORY - i) * step_m, 0.0]) for i in range(T_HISTORY)])[None]
        .expand(batch, -1, -1)
        .clone(),
        ego_history_mask=torch.ones(batch, T_HISTORY, dtype=torch.bool),
    )
