"""The VAD network: Prediction shapes for every preset, the encode/decode seam, the temporal queue,
and a backward pass that reaches every trainable parameter."""

from dataclasses import replace
from pathlib import Path

import pytest
import torch
from vad_model_cases import one_thread, toy_targets

from vad.config import resolve_config
from vad.conventions import BOX_DIM, DETECTION_CLASSES, DT, T_FUTURE, Command, EgoStatus
from vad.losses.criterion import build_criterion
from vad.model import build_model
from vad.model.example_inputs import example_inputs


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def nano(*sets):
    return resolve_config([CONFIGS / "nano.toml"], list(sets))


def check_prediction(pred, cfg, b):
    m = cfg.model
    qa, qm, k = m.num_agent_queries, m.num_map_queries, m.num_modes
    expected = {
        "boxes": (b, qa, BOX_DIM),
        "class_logits": (b, qa, len(DETECTION_CLASSES)),
        "motion": (b, qa, k, T_FUTURE, 2),
        "mode_logits": (b, qa, k),
        "map_points": (b, qm, m.map_points, 2),
        "map_logits": (b, qm, 3),
        "plans": (b, len(Command), T_FUTURE, 2),
        "plan": (b, T_FUTURE, 2),
        "bev": (b, m.embed_dims, *m.bev_size),
    }
    for name, shape in expected.items():
        value = getattr(pred, name)
        assert tuple(value.shape) == shape, name
        assert torch.isfinite(value).all(), name
    assert len(pred.aux["agent_codes"]) == m.decoder_layers


def test_nano_forward_shapes_and_command_selection():
    cfg = nano()
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    inputs = example_inputs(2, cfg.data.queue_length + 1, cfg.data.image_size)
    inputs.command = torch.tensor([int(Command.TURN_LEFT), int(Command.STRAIGHT)])
    with torch.no_grad():
        pred = model(inputs)
    check_prediction(pred, cfg, 2)
    assert torch.equal(pred.plan[0], pred.plans[0, Command.TURN_LEFT])
    assert torch.equal(pred.plan[1], pred.plans[1, Command.STRAIGHT])
    with pytest.raises(ValueError, match="valid values are 0..2"), torch.no_grad():
        model(replace(inputs, command=torch.tensor([3, 0])))
    # motion is absolute: box centre plus the offsets relative to it
    assert torch.allclose(pred.motion - pred.boxes[:, :, None, None, :2], pred.aux["motion_offsets"], atol=1e-5)


def test_encode_decode_seam_and_temporal_queue():
    cfg = nano()
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    two = example_inputs(1, 2, cfg.data.image_size, seed=3)
    with torch.no_grad():
        full = model(two)
        seam = model.decode(model.encode(two), two)
        assert torch.equal(full.plan, seam.plan)
        # with the previous frame marked invalid the output equals running the current frame alone
        invalid = replace(two, frame_valid=torch.tensor([[False, True]]))
        one = replace(two, **{f: getattr(two, f)[:, -1:] for f in ("images", "intrinsics", "cam_to_ego", "ego_to_img", "frame_to_t0", "frame_valid")})
        assert torch.allclose(model(invalid).bev, model(one).bev, atol=1e-5)
        # and a valid previous frame changes the BEV
        assert not torch.allclose(full.bev, model(one).bev, atol=1e-4)


def test_ego_status_switch():
    torch.manual_seed(0)
    on = build_model(nano("model.use_ego_status=true")).eval()
    off = build_model(nano("model.plan_prior=none", "model.use_ego_status=false")).eval()
    inputs = example_inputs(1, 1, nano().data.image_size)
    fast = replace(inputs, ego_status=inputs.ego_status * 3)
    with torch.no_grad():
        assert not torch.allclose(on(inputs).plan, on(fast).plan)
        assert torch.equal(off(inputs).plan, off(fast).plan)


def test_velocity_prior_starts_at_constant_velocity():
    torch.manual_seed(0)
    model = build_model(nano("model.plan_prior=constant_velocity")).eval()
    inputs = example_inputs(2, 1, nano().data.image_size)
    status = torch.zeros_like(inputs.ego_status)
    status[:, EgoStatus.VX], status[:, EgoStatus.VY] = torch.tensor([8.0, 0.0]), torch.tensor([0.5, -1.0])
    with torch.no_grad():
        plans = model(replace(inputs, ego_status=status)).plans  # (B, C, T_f, 2)
    t = torch.arange(1, T_FUTURE + 1, dtype=plans.dtype) * DT
    expected = t[None, :, None] * status[:, None, [EgoStatus.VX, EgoStatus.VY]]  # (B, T_f, 2)
    assert torch.allclose(plans, expected[:, None].expand_as(plans), atol=1e-5)
    with pytest.raises(ValueError, match="plan_prior.*use_ego_status"):
        nano("model.use_ego_status=false")


def test_ctra_prior_is_the_status_extrapolation_and_differentiable():
    from vad.model.kinematic_prior import ctra_plan

    torch.manual_seed(0)
    model = build_model(nano("model.plan_prior=ctra")).eval()
    inputs = example_inputs(2, 1, nano().data.image_size)
    status = torch.tensor([[6.0, 0.0, -1.0, 0.0, 0.1], [3.0, 0.5, 0.5, 0.0, -0.2]])
    with torch.no_grad():
        plans = model(replace(inputs, ego_status=status)).plans
    assert torch.allclose(plans, ctra_plan(status)[:, None].expand_as(plans), atol=1e-5)
    s = status.clone().requires_grad_(True)
    ctra_plan(s).sum().backward()
    assert torch.isfinite(s.grad).all() and s.grad[:, EgoStatus.AX].abs().min() > 0


def test_backward_reaches_every_trainable_parameter():
    cfg = nano()
    torch.manual_seed(0)
    model = build_model(cfg).train()
    crit = build_criterion(cfg)
    inputs = example_inputs(1, cfg.data.queue_length + 1, cfg.data.image_size)
    inputs = replace(inputs, ego_status=inputs.ego_status + 1.0)  # moving: the prior plan misses the toy plan
    targets = toy_targets(1)
    # offsets of deformable attention start with zero weights (no gradient to the query position
    # encodings at step 0), so take one step before checking
    opt = torch.optim.SGD(model.parameters(), lr=1e-3)
    crit(model(inputs), targets)["total"].backward()
    opt.step()
    opt.zero_grad()
    crit(model(inputs), targets)["total"].backward()
    missing = [n for n, p in model.named_parameters() if p.requires_grad and (p.grad is None or not p.grad.abs().sum() > 0)]
    assert not missing, missing


def test_frozen_stages_and_norm_eval():
    cfg = nano("model.backbone_frozen_stages=1", "model.backbone_norm_eval=true")
    model = build_model(cfg).train()
    assert not any(p.requires_grad for p in model.backbone.stem.parameters())
    assert not any(p.requires_grad for p in model.backbone.stages[0].parameters())
    assert all(p.requires_grad for p in model.backbone.stages[1].parameters())
    bns = [m for m in model.backbone.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    assert bns and not any(m.training for m in bns)
    assert model.bev_encoder.training


def test_unknown_backbone_lists_choices():
    from vad.config import ConfigError

    with pytest.raises(ConfigError, match="resnet18, resnet34, resnet50"):
        nano("model.backbone=vgg16")


def test_local_backbone_weights(tmp_path):
    import torchvision

    ref = torchvision.models.resnet18(weights=None)
    path = tmp_path / "r18.pt"
    torch.save({"state_dict": ref.state_dict()}, path)
    model = build_model(nano(f"model.backbone_weights={path.as_posix()!r}".replace("'", '"')))
    assert torch.equal(model.backbone.stem[0].weight, ref.conv1.weight)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt"):
        build_model(nano(f'model.backbone_weights="{bad.as_posix()}"'))
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        build_model(nano(f'model.backbone_weights="{(tmp_path / "missing.pt").as_posix()}"'))


@pytest.mark.slow
@pytest.mark.parametrize("preset, cameras, sets", [("tiny", 6, []), ("base", 1, ["model.encoder_layers=1", "model.decoder_layers=1"])])
def test_paper_presets_forward_at_real_size(preset, cameras, sets):
    """Real image, BEV and query sizes at batch 1; base with one camera and one layer per stack to stay
    within the CPU test budget (more layers of the same shapes add time, not new shapes)."""
    full = resolve_config([CONFIGS / f"{preset}.toml"])
    assert full.model.backbone == "resnet50" and full.model.embed_dims == 256
    assert full.model.num_agent_queries == 300 and full.model.num_map_queries == 100
    layers = {"tiny": 3, "base": 6}[preset]
    assert full.model.encoder_layers == layers and full.model.decoder_layers == layers
    cfg = resolve_config([CONFIGS / f"{preset}.toml"], sets)
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    inputs = example_inputs(1, 1, cfg.data.image_size, cameras=cameras)
    with torch.no_grad():
        pred = model(inputs)
    check_prediction(pred, cfg, 1)
