"""The trained-VAD planner in the closed loop: rendered cameras -> Inputs -> plan, with an untrained net."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

NANO = Path(__file__).resolve().parents[1] / "configs" / "nano.toml"


@pytest.mark.slow
def test_vad_planner_drives_an_episode_from_rendered_images(tmp_path):
    from vad.config import resolve_config
    from vad.config.loader import config_to_dict
    from vad.model import build_model
    from vad.sim.episode import run_episode
    from vad.train.checkpoint import save_checkpoint

    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = resolve_config([str(NANO)], ["data.image_size=[96, 64]"])
    model = build_model(cfg)
    ckpt = save_checkpoint(tmp_path / "nano.pt", {"model": model.state_dict(), "step": 0,
                                                  "config": config_to_dict(cfg)})
    r = run_episode(0, 0, "vad", "qp", seconds=1.0, ckpt=str(ckpt), keep_frames=True)
    assert r.metrics["replans"] == 2 and sum(r.metrics["filter_status_counts"].values()) == 2
    raw = r.frames[1]["raw"]
    assert raw.shape == (6, 2) and np.all(np.isfinite(raw))
    with pytest.raises(ValueError, match="needs a checkpoint"):
        run_episode(0, 0, "vad", "none", seconds=0.5)


def test_vad_planner_renders_with_the_scenes_light_and_a_shade_per_vehicle(tmp_path, monkeypatch):
    import vad.synth.camera_images as camera_images
    from vad.config import resolve_config
    from vad.config.loader import config_to_dict
    from vad.model import build_model
    from vad.sim.episode import run_episode
    from vad.train.checkpoint import save_checkpoint

    torch.manual_seed(0)
    cfg = resolve_config([str(NANO)], ["data.image_size=[96, 64]"])
    ckpt = save_checkpoint(tmp_path / "nano.pt", {"model": build_model(cfg).state_dict(), "step": 0,
                                                  "config": config_to_dict(cfg)})
    calls = []
    render = camera_images.render_views

    def recording(*args, **kw):
        calls.append(kw)
        return render(*args, **kw)

    monkeypatch.setattr(camera_images, "render_views", recording)
    run_episode(3, 0, "vad", "none", seconds=1.0, ckpt=str(ckpt))  # episode 3 of seed 0: vad data synth's scene 3
    assert len(calls) == 2
    assert all(c["lighting"] == camera_images.scene_lighting(3) for c in calls)
    ids = calls[0]["instance_ids"]
    assert ids and len(set(ids)) == len(ids) and calls[1]["instance_ids"] == ids  # one stable shade per vehicle
