"""The planning losses on hand-made scenes: imitation, ego-agent collision, ego-boundary, ego-lane direction."""

import math

import pytest
import torch
from vad_model_cases import one_thread

from vad.losses.config import LossConfig
from vad.losses.imitation import imitation_loss
from vad.losses.planning_constraints import boundary_loss, collision_loss, direction_loss


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield

CFG = LossConfig()
T = 6


def straight_plan(speed_step=2.0, y=0.0):
    steps = torch.arange(1, T + 1, dtype=torch.float32)
    return torch.stack([speed_step * steps, torch.full_like(steps, y)], -1)[None]  # (1, T, 2)


def agent_at_offset(plan, dx, dy):
    """(1, 1, T, 2): an agent keeping a fixed offset from the plan at every step."""
    return (plan + torch.tensor([dx, dy]))[:, None]


@pytest.mark.parametrize("dx, dy", [(3.5, 0.0), (0.0, 1.6), (2.8, 1.5), (-3.2, 0.3)])
def test_collision_zero_beyond_thresholds(dx, dy):
    plan = straight_plan()
    loss = collision_loss(plan, agent_at_offset(plan, dx, dy), torch.tensor([[0.9]]), CFG)
    assert loss.item() == 0.0


@pytest.mark.parametrize("dx, dy", [(1.0, 0.5), (-2.0, -1.0), (0.3, 0.0)])
def test_collision_equals_threshold_minus_distance_inside(dx, dy):
    plan = straight_plan().requires_grad_(True)
    loss = collision_loss(plan, agent_at_offset(plan.detach(), dx, dy), torch.tensor([[0.9]]), CFG)
    expected = (CFG.col_longitudinal - abs(dx)) + (CFG.col_lateral - abs(dy))
    assert loss.item() == pytest.approx(expected, abs=1e-5)
    loss.backward()
    # the gradient step moves the plan away from the agent
    away = -plan.grad[0, 0]
    assert away[0] * dx <= 0 and (dy == 0 or away[1] * dy < 0)


def test_collision_ignores_low_scores_and_picks_closest():
    plan = straight_plan()
    agents = torch.cat([agent_at_offset(plan, 1.0, 0.0), agent_at_offset(plan, 2.0, 1.0)], 1)
    assert collision_loss(plan, agents, torch.tensor([[0.4, 0.3]]), CFG).item() == 0.0
    # only the second is confident: it alone counts
    only_second = collision_loss(plan, agents, torch.tensor([[0.4, 0.9]]), CFG).item()
    assert only_second == pytest.approx((3.0 - 2.0) + (1.5 - 1.0), abs=1e-5)
    # both confident: the closest (the first) is the one that counts
    both = collision_loss(plan, agents, torch.tensor([[0.9, 0.9]]), CFG).item()
    assert both == pytest.approx((3.0 - 1.0) + 1.5, abs=1e-5)
    # no agents at all
    assert collision_loss(plan, plan.new_zeros(1, 0, T, 2), plan.new_zeros(1, 0), CFG).item() == 0.0


def line(y, x0=-30.0, x1=30.0, points=20):
    xs = torch.linspace(x0, x1, points)
    return torch.stack([xs, torch.full_like(xs, y)], -1)


def test_boundary_loss():
    plan = straight_plan()
    near = line(0.4)[None, None]  # (1, 1, P, 2)
    assert boundary_loss(plan, near, torch.tensor([[0.9]]), CFG).item() == pytest.approx(0.6, abs=1e-5)
    assert boundary_loss(plan, line(2.0)[None, None], torch.tensor([[0.9]]), CFG).item() == 0.0
    assert boundary_loss(plan, near, torch.tensor([[0.2]]), CFG).item() == 0.0  # not confident
    # distance to the polyline, not to its vertices: a two-point boundary 0.5 m beside the whole plan
    sparse = line(0.5, points=2)[None, None]
    assert boundary_loss(plan, sparse, torch.tensor([[0.9]]), CFG).item() == pytest.approx(0.5, abs=1e-5)


def test_direction_loss_zero_when_aligned_and_modulo_pi():
    plan = straight_plan()
    aligned = line(1.0)[None, None]
    assert direction_loss(plan, aligned, torch.tensor([[0.9]]), CFG).item() == pytest.approx(0.0, abs=1e-6)
    reversed_lane = aligned.flip(2)
    assert direction_loss(plan, reversed_lane, torch.tensor([[0.9]]), CFG).item() == pytest.approx(0.0, abs=1e-6)


def test_direction_loss_angle_inside_range_only():
    plan = straight_plan()
    s = torch.linspace(-30, 30, 20)
    diagonal = torch.stack([s, s - 6.0], -1)[None, None]  # 45 degrees, passes through the plan at x = 6
    loss = direction_loss(plan, diagonal, torch.tensor([[0.9]]), CFG).item()
    # plan points (2t, 0) lie |2t - 6| / sqrt(2) from the diagonal: within 2 m for t = 2, 3, 4
    assert loss == pytest.approx(math.pi / 4 * 3 / T, abs=1e-4)
    tilted_far = torch.stack([s, 0.3 * s + 30.0], -1)[None, None]
    assert direction_loss(plan, tilted_far, torch.tensor([[0.9]]), CFG).item() == 0.0
    # a standing plan has no direction: no loss, no NaN gradient
    still = torch.zeros(1, T, 2, requires_grad=True)
    out = direction_loss(still, diagonal, torch.tensor([[0.9]]), CFG)
    out.backward()
    assert out.item() == 0.0 and torch.isfinite(still.grad).all()


def test_imitation_masks_invalid_steps():
    plan = straight_plan()
    gt = plan.clone()
    gt[0, 4:] += 10.0
    mask = torch.ones(1, T, dtype=torch.bool)
    assert imitation_loss(plan, gt, mask).item() == pytest.approx(10.0 * 4 / 12, abs=1e-5)
    mask[0, 4:] = False
    assert imitation_loss(plan, gt, mask).item() == 0.0
