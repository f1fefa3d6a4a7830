"""Hand-made ground truth for the model and loss tests: a few agents driving along x, three lane lines
and a closed crossing, the ego driving straight at 8 m/s (all in the t0 ego frame)."""

from __future__ import annotations

import contextlib

import torch

from vad.conventions import BOX_DIM, MAP_POINTS, T_FUTURE, Box, MapClass
from vad.data.sample import Targets


def crossing(cx: float, cy: float, half_x: float, half_y: float, points: int = MAP_POINTS) -> torch.Tensor:
    """(P, 2) closed rectangle outline, first point == last point, evenly spaced along its perimeter."""
    corners = torch.tensor(
        [[cx - half_x, cy - half_y], [cx + half_x, cy - half_y], [cx + half_x, cy + half_y], [cx - half_x, cy + half_y]]
    )
    ring = torch.cat([corners, corners[:1]])
    seg = (ring[1:] - ring[:-1]).norm(dim=-1)
    cum = torch.cat([torch.zeros(1), seg.cumsum(0)])
    s = torch.linspace(0, float(cum[-1]), points)
    idx = torch.searchsorted(cum, s, right=True).clamp(1, 4) - 1
    frac = ((s - cum[idx]) / seg[idx])[:, None]
    out = ring[idx] + frac * (ring[idx + 1] - ring[idx])
    out[-1] = out[0]
    return out


def toy_targets(batch: int = 1, agents: int = 4, seed: int = 0) -> Targets:
    g = torch.Generator().manual_seed(seed)
    a, m, t = agents + 2, 6, T_FUTURE
    boxes = torch.zeros(batch, a, BOX_DIM)
    boxes[:, :, Box.X] = torch.rand(batch, a, generator=g) * 40 - 20
    boxes[:, :, Box.Y] = torch.rand(batch, a, generator=g) * 16 - 8
    boxes[:, :, Box.Z] = 0.8
    boxes[:, :, Box.L], boxes[:, :, Box.W], boxes[:, :, Box.H] = 4.5, 1.9, 1.6
    boxes[:, :, Box.VX] = 5.0
    steps = torch.arange(1, t + 1, dtype=torch.float32)
    future = boxes[:, :, None, :2] + torch.stack([2.5 * steps, torch.zeros(t)], -1)
    agent_mask = torch.zeros(batch, a, dtype=torch.bool)
    agent_mask[:, :agents] = True
    future_mask = agent_mask[..., None].expand(batch, a, t).clone()
    future_mask[:, 0, -2:] = False  # one agent leaves the log early
    xs = torch.linspace(-28, 28, MAP_POINTS)
    lines = [(MapClass.BOUNDARY, -7.0), (MapClass.DIVIDER, -3.5), (MapClass.DIVIDER, 0.0 + 1.75), (MapClass.BOUNDARY, 7.0)]
    map_points = torch.zeros(batch, m, MAP_POINTS, 2)
    labels = torch.zeros(batch, m, dtype=torch.long)
    for i, (cls, y) in enumerate(lines):
        map_points[:, i] = torch.stack([xs, torch.full_like(xs, y)], -1)
        labels[:, i] = int(cls)
    map_points[:, 4] = crossing(15.0, 0.0, 2.0, 7.0)
    labels[:, 4] = int(MapClass.PED_CROSSING)
    map_mask = torch.zeros(batch, m, dtype=torch.bool)
    map_mask[:, :5] = True
    ego_future = torch.stack([4.0 * steps, torch.zeros(t)], -1)[None].expand(batch, t, 2).clone()
    return Targets(
        boxes=boxes,
        labels=torch.randint(0, 10, (batch, a), generator=g),
        agent_mask=agent_mask,
        agent_future=future,
        agent_future_mask=future_mask,
        map_points=map_points,
        map_labels=labels,
        map_mask=map_mask,
        ego_future=ego_future,
        ego_future_mask=torch.ones(batch, t, dtype=torch.bool),
    )


@contextlib.contextmanager
def one_thread():
    """Run torch on one thread inside (the CPU is shared; oversubscribed threads slow everything down)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def nano_loss_terms(sets: list[str]) -> dict:
    """The weighted loss terms of a seeded nano (with `sets`) on example inputs and the toy targets."""
    from pathlib import Path

    from vad.config import resolve_config
    from vad.losses.criterion import build_criterion
    from vad.model import build_model
    from vad.model.example_inputs import example_inputs

    cfg = resolve_config([Path(__file__).resolve().parents[1] / "configs" / "nano.toml"], sets)
    with one_thread():
        torch.manual_seed(0)
        model, criterion = build_model(cfg), build_criterion(cfg)
        inputs = example_inputs(1, cfg.data.queue_length + 1, tuple(cfg.data.image_size))
        return criterion(model(inputs), toy_targets())
