"""The trained VAD as a closed-loop planner: six freshly rendered camera images per replanning step.

At each replan the synthetic world's renderer (vad.synth.camera_images.render_views, the same ground raster,
camera rig, scene light and per-vehicle shading `vad data synth` writes datasets with, at the checkpoint's
`data.image_size`) draws the six cameras at the ego's real pose; the images are normalised as
vad.data.images.ImagePipeline does (no augmentation) and packed into `Inputs` the way
vad.data.dataset.RecordDataset does: L = queue_length + 1 frames, the previous ones from earlier replans
0.5 s apart (one keyframe interval), `frame_to_t0` from the recorded poses, `ego_to_img` by vad.data.projection.ego_to_image. The command follows the route (the
privileged plan's lateral offset at 3 s, vad.conventions.command_from_future); the ego status is the
bicycle's (velocity, acceleration, yaw rate in the current ego frame).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vad.conventions import T_HISTORY, command_from_future
from vad.sim.scene_view import world_to_ego

GROUND_RESOLUTION = 0.1  # [m/px] as the synthetic datasets
GROUND_MARGIN = 70.0  # [m] ground raster extent around the ego's route


def pose_matrix(x: float, y: float, yaw: float) -> np.ndarray:
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:2, 3] = (x, y)
    return m


class VadPlanner:
    """Callable (traffic, view) -> (T, 2) [m] plan of a checkpoint, for one episode's scene."""

    def __init__(self, ckpt: str, scene, ground_seed: int, device: str = "cpu"):
        import torch

        from vad.infer.predictor import load_model
        from vad.synth.camera_images import scene_ground, scene_lighting
        from vad.synth.rig import rig

        self.torch = torch
        self.model, self.cfg, _ = load_model(ckpt, device)
        self.device = device
        self.size = tuple(int(v) for v in self.cfg.data.image_size)  # (W, H) [px]
        self.sensors = [s for s in rig(self.size) if s.modality == "camera"]
        self.intr = np.stack([np.asarray(s.intrinsic, dtype=np.float64) for s in self.sensors])  # (N, 3, 3)
        self.c2e = np.stack([s.to_ego() for s in self.sensors])  # (N, 4, 4)
        tile = scene.tile
        path = scene.agents[0].path
        xy = path.xy
        cx, cy = tile.centre
        half = max(abs(xy[:, 0] - cx).max(), abs(xy[:, 1] - cy).max()) + GROUND_MARGIN
        bounds = (max(xy[:, 0].min() - GROUND_MARGIN, cx - half), max(xy[:, 1].min() - GROUND_MARGIN, cy - half),
                  min(xy[:, 0].max() + GROUND_MARGIN, cx + half), min(xy[:, 1].max() + GROUND_MARGIN, cy + half))
        self.ground = scene_ground(tile, bounds, ground_seed, GROUND_RESOLUTION)
        # the scene's light and one shade per vehicle, as `vad data synth` renders the scene of this seed
        self.lighting = scene_lighting(ground_seed)
        self.instance_prefix = f"{ground_seed}-"  # + the agent's index: its stable shade
        self.frames: deque = deque(maxlen=self.cfg.data.queue_length + 1)  # (ego_to_world, images)
        self.poses: deque = deque(maxlen=T_HISTORY)  # earlier replanning poses (x, y), oldest first
        self.mean = torch.tensor(self.cfg.data.image_mean).view(1, 3, 1, 1)
        self.std = torch.tensor(self.cfg.data.image_std).view(1, 3, 1, 1)

    def render(self, traffic, e2w: np.ndarray):
        """(N, 3, H, W) normalised images at the ego pose `e2w` (4, 4)."""
        from vad.synth.camera_images import render_views

        poses = traffic.world_poses()
        others = [i for i in range(len(traffic.agents)) if i != traffic.ego]
        lwh = np.array([traffic.agents[i].size for i in others], dtype=np.float64).reshape(-1, 3)
        boxes = np.concatenate([poses[others, :2], lwh[:, 2:3] / 2, lwh, poses[others, 2:3]], axis=1)  # (N, 7)
        imgs = render_views(self.ground, boxes, [traffic.agents[i].category for i in others], self.sensors, e2w,
                            self.size, instance_ids=[f"{self.instance_prefix}{i}" for i in others], lighting=self.lighting)
        t = self.torch.from_numpy(np.stack(imgs)).permute(0, 3, 1, 2).float().div_(255.0)
        return (t - self.mean) / self.std

    def __call__(self, traffic, view) -> np.ndarray:
        from vad.data.projection import ego_to_image
        from vad.data.sample import Inputs
        from vad.sim.planners import privileged

        torch = self.torch
        st = traffic.ego_state
        e2w = pose_matrix(st.x, st.y, st.yaw)
        self.frames.append((e2w, self.render(traffic, e2w)))
        L = self.cfg.data.queue_length + 1
        n, (w, h) = len(self.sensors), self.size
        images = torch.zeros(L, n, 3, h, w)
        f2t0 = np.tile(np.eye(4), (L, 1, 1))
        valid = np.zeros(L, dtype=bool)
        w2e = np.linalg.inv(e2w)
        for k, (pose, imgs) in enumerate(reversed(self.frames)):  # current frame at index L - 1
            li = L - 1 - k
            images[li] = imgs
            f2t0[li] = w2e @ pose
            valid[li] = True
        intr = np.broadcast_to(self.intr, (L, n, 3, 3)).copy()
        c2e = np.broadcast_to(self.c2e, (L, n, 4, 4)).copy()
        hist = np.zeros((T_HISTORY, 2))
        hmask = np.zeros(T_HISTORY, dtype=bool)
        for k, (x, y) in enumerate(reversed(self.poses)):
            hist[T_HISTORY - 1 - k] = world_to_ego(np.array([x, y]), st.x, st.y, st.yaw)[0]
            hmask[T_HISTORY - 1 - k] = True
        self.poses.append((st.x, st.y))
        command = int(command_from_future(float(privileged(traffic, view)[-1, 1])))
        status = [view.speed, 0.0, view.accel, view.speed * view.yaw_rate, view.yaw_rate]
        f = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)[None]  # noqa: E731
        inputs = Inputs(
            images=images[None], intrinsics=f(intr), cam_to_ego=f(c2e), ego_to_img=f(ego_to_image(intr, c2e)),
            frame_to_t0=f(f2t0), frame_valid=torch.from_numpy(valid)[None], ego_status=f(status),
            command=torch.tensor([command], dtype=torch.long), ego_history=f(hist),
            ego_history_mask=torch.from_numpy(hmask)[None],
        ).to(self.device)
        with torch.inference_mode():
            pred = self.model(inputs)
        plan = pred.plan[0].float().cpu().numpy().astype(np.float64)
        if not np.all(np.isfinite(plan)):
            raise ValueError("the VAD plan holds non-finite values")
        return plan
