"""The training loop of `vad train`: one entry point for one process or many (torchrun).

Rank 0 alone logs (TensorBoard, progress bar) and writes checkpoints. A run stops at `train.steps`
optimizer steps (or `train.epochs`, or `train.time_budget_s`), checkpointing atomically every
`train.ckpt_every` steps and at the end; `resume=True` continues from the run's newest complete checkpoint
(`vad.train.checkpoint.latest_checkpoint`: last.pt normally) with the same data order and RNG states, so the loss curve continues as if never interrupted.
"""

from __future__ import annotations

import json
import math
import sys
import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

from vad.config import Config, config_to_dict
from vad.config.loader import config_from_dict
from vad.losses.criterion import NonFiniteLossError
from vad.train.checkpoint import (
    CheckpointError,
    latest_checkpoint,
    link_latest,
    load_checkpoint,
    parameters_finite,
    rng_state,
    save_checkpoint,
    set_rng_state,
    step_checkpoints,
)
from vad.train.distributed import DistInfo, barrier, init_distributed, shutdown
from vad.train.interrupt import DeferredStop
from vad.train.sampler import ResumableSampler
from vad.train.schedule import build_optimizer, build_scheduler

# config sections that must agree between a checkpoint and the run that resumes or evaluates it
ARCHITECTURE_SECTIONS = ("model", "data")
# train keys that --resume takes from the checkpoint (the restored optimizer's parameter groups and the
# scheduler's base lrs carry them): a run that changes one is refused, since its value would be ignored
RESTORED_TRAIN_KEYS = ("lr", "weight_decay", "adam_eps", "backbone_lr_mult")
# train keys that take effect on --resume but change the data order, the schedule or the steps, so the
# resumed run is no longer the uninterrupted one: a changed value is named in a warning
TRAJECTORY_TRAIN_KEYS = ("batch_size", "steps", "epochs", "time_budget_s", "warmup_steps", "warmup_ratio",
                         "min_lr_ratio", "warmup_fraction", "grad_clip", "amp", "split", "subset")


class TrainingError(RuntimeError):
    """A run that cannot go on: bad records, a config that does not fit the checkpoint, a non-finite loss."""


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped a run at the end of a step; `path` is the checkpoint saved there."""

    def __init__(self, step: int, path: Path, signum: int) -> None:
        super().__init__(f"interrupted at step {step}")
        self.step, self.path, self.signum = step, path, signum


@dataclass
class TrainSummary:
    steps: int
    seconds: float
    last_losses: dict[str, float]
    best_val: dict[str, float] = field(default_factory=dict)
    run_dir: str = ""
    samples_per_s: float = 0.0
    world_size: int = 1
    peak_memory_mb: float = 0.0  # CUDA peak allocated memory; on the CPU this process's peak resident set [MiB]
    start_step: int = 0  # the step this process started from (> 0 on --resume); `steps` is the final step
    train_seconds: float = 0.0  # [s] in training steps (data loading included), `samples_per_s` is over it;
    # `seconds` also counts validation and checkpoints


def _peak_rss_mib() -> float:
    """This process's peak resident set size [MiB] (0.0 where the platform does not report it). On Linux
    /proc/self/status VmHWM: getrusage's ru_maxrss carries over fork and exec, so a process started by a
    bigger one (`vad bench train`, torchrun) would report its parent's peak."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2**10  # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource
    except ImportError:  # not on Windows
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes on macOS, KiB on Linux


def config_mismatch(a: dict, b: dict, sections=ARCHITECTURE_SECTIONS) -> list[str]:
    """Dotted keys whose values differ between two config dicts, within `sections`."""
    out = []
    for s in sections:
        sa, sb = a.get(s, {}), b.get(s, {})
        for k in sorted(set(sa) | set(sb)):
            if sa.get(k) != sb.get(k):
                out.append(f"{s}.{k}: checkpoint {sb.get(k)!r} vs run {sa.get(k)!r}")
    return out


def _autocast(cfg: Config, device: torch.device):
    mode = cfg.train.amp
    if mode == "bf16" or (mode == "auto" and device.type == "cuda"):
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)
    return nullcontext()


def _is_oom(e: BaseException) -> bool:
    return isinstance(e, torch.cuda.OutOfMemoryError) or "out of memory" in str(e).lower()


def _log_lines_up_to(log: Path, step: int) -> list[str]:
    """The lines of the loss log up to `step`: those logged after the checkpoint (a killed run) are dropped,
    and so is a last line cut off mid-write; a broken line before it is an error naming the file and line."""
    lines = [ln for ln in log.read_text().splitlines() if ln.strip()]
    kept = []
    for i, ln in enumerate(lines):
        try:
            entry = json.loads(ln)
            logged = int(entry["step"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            if i == len(lines) - 1:
                print(f"vad train: {log}:{i + 1}: dropped a last line cut off mid-write", file=sys.stderr)
                break
            raise TrainingError(f"{log}:{i + 1}: not a loss-log line with a 'step' ({type(e).__name__}); "
                                f"repair or remove the file to resume") from None
        if logged <= step:
            kept.append(ln)
    return kept


class Trainer:
    def __init__(self, cfg: Config, data_dir: str | Path, run_dir: str | Path, resume: bool = False,
                 progress: bool = True, device: str = "auto") -> None:
        from vad.data.dataset import RecordDataset, build_dataloader
        from vad.data.manifest import RecordStore, UnknownSplitError
        from vad.losses.criterion import build_criterion
        from vad.model.build import build_model

        self.info: DistInfo = init_distributed(device)
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.progress = progress and self.info.is_main
        torch.manual_seed(cfg.seed)
        data_dir = self.data_dir = Path(data_dir)
        if not (data_dir / "manifest.json").is_file():
            raise TrainingError(f"{data_dir}: no records here (manifest.json missing); run `vad data convert`")
        splits = RecordStore(data_dir).manifest.splits
        for key in ("split", "val_split"):  # the validation split too: it is read only after the training
            name = getattr(cfg.train, key)
            if name not in splits:
                raise UnknownSplitError(
                    f"train.{key} = {name!r}: unknown split; {data_dir} has: {sorted(splits)}")
        self.dataset = RecordDataset(data_dir, cfg.train.split, cfg.data, train=True)
        if cfg.train.subset > 0:
            self.dataset.tokens = self.dataset.tokens[: cfg.train.subset]
        if len(self.dataset) == 0:
            raise TrainingError(f"{data_dir}: split '{cfg.train.split}' has no samples")
        self.sampler = ResumableSampler(len(self.dataset), cfg.seed, self.info.rank, self.info.world_size,
                                        shuffle=True, batch_size=cfg.train.batch_size)
        self.loader = build_dataloader(self.dataset, cfg.data, batch_size=cfg.train.batch_size,
                                       sampler=self.sampler)
        # each new iterator draws a base seed; from a generator of its own it leaves the global RNG (and so
        # dropout) untouched, or a resumed run would drift from an uninterrupted one
        self.loader.generator = torch.Generator().manual_seed(cfg.seed + self.info.rank)
        self.model = build_model(cfg).to(self.info.device)
        self.ddp = (DistributedDataParallel(self.model, find_unused_parameters=False)
                    if self.info.enabled else self.model)
        self.criterion = build_criterion(cfg)
        self.optimizer = build_optimizer(self.model, cfg.train)
        per_epoch = self.sampler.batches_per_epoch
        self.total_steps = cfg.train.steps or cfg.train.epochs * per_epoch
        self.elapsed_s = 0.0  # training time of earlier (resumed) processes [s]
        self.step_lr = 0.0  # the main group's lr at the last optimizer step (TensorBoard "lr" at that step)
        self._started = time.monotonic()
        progress = None
        if self.total_steps == 0:  # bounded by time alone: the lr follows the elapsed fraction of the budget
            self.total_steps = 10**7
            progress = self._progress
        self.scheduler = build_scheduler(self.optimizer, self.total_steps, cfg.train, progress)
        self.step = 0
        self.best_val: dict[str, float] = {}
        self._stop = DeferredStop("\nvad train: stopping at the end of this step to save a checkpoint "
                                  "(again: stop at once, unsaved)\n")
        if resume:
            self._resume()
        self.writer = None
        if self.info.is_main:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            (self.run_dir / "config.json").write_text(json.dumps(config_to_dict(cfg), indent=2))
            try:
                from torch.utils.tensorboard import SummaryWriter  # optional: the `train` extra

                self.writer = SummaryWriter(str(self.run_dir / "tb"))
            except ImportError:
                self.writer = None

    # --- checkpoints --------------------------------------------------------------------------------
    def _resume(self) -> None:
        last = latest_checkpoint(self.run_dir)
        if last is None:
            for c in [self.run_dir / "last.pt", *step_checkpoints(self.run_dir)[::-1]]:
                if c.is_file():  # there is one, but none loads: say why (CheckpointError names the file)
                    load_checkpoint(c)
            raise TrainingError(f"{self.run_dir}: --resume given but there is no checkpoint here")
        ckpt = load_checkpoint(last)
        missing = [k for k in ("optimizer", "scheduler") if k not in ckpt]
        if missing:
            raise TrainingError(f"{last}: cannot resume from it: no {' and no '.join(missing)} state "
                                f"(a weights-only checkpoint: `vad predict` reads it, training cannot continue from it)")
        run_cfg = config_to_dict(self.cfg)
        diff = config_mismatch(run_cfg, ckpt["config"])
        if diff:
            raise TrainingError(f"{last}: the config does not match the checkpoint:\n  " + "\n  ".join(diff))
        now, then = run_cfg.get("train", {}), ckpt["config"].get("train", {})
        changed = [k for k in sorted(set(now) | set(then)) if now.get(k) != then.get(k)]
        ignored = [f"train.{k}: checkpoint {then.get(k)!r} vs run {now.get(k)!r}" for k in changed
                   if k in RESTORED_TRAIN_KEYS]
        if ignored:
            raise TrainingError(f"{last}: --resume restores the optimizer with the checkpoint's values, so these "
                                "changes would be ignored (train a new run to change them):\n  " + "\n  ".join(ignored))
        moved = [f"train.{k} {then.get(k)!r} -> {now.get(k)!r}" for k in changed if k in TRAJECTORY_TRAIN_KEYS]
        if moved and self.info.is_main:
            print(f"vad train: resuming with {', '.join(moved)}: the run goes on with the new values and no longer "
                  "matches an uninterrupted run", file=sys.stderr)
        self.model.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.scheduler.load_state_dict(ckpt["scheduler"])
        self.step = int(ckpt["step"])
        self.elapsed_s = float(ckpt.get("elapsed_s", 0.0))
        self.best_val = dict(ckpt.get("best_val", {}))
        rng = ckpt.get("rng", [])
        if self.info.rank < len(rng):
            set_rng_state(rng[self.info.rank])
        log = self.run_dir / "losses.jsonl"
        if self.info.is_main and log.is_file():
            kept = _log_lines_up_to(log, self.step)
            log.write_text("".join(ln + "\n" for ln in kept))

    def _gather_rng(self) -> list[dict]:
        state = rng_state()
        if not self.info.enabled:
            return [state]
        out: list = [None] * self.info.world_size
        dist.all_gather_object(out, state)
        return out

    def save(self, name: str | None = None, collective: bool = True) -> Path | None:
        """Every rank calls this (RNG states are gathered) unless `collective` is False (rank 0 only)."""
        rng = self._gather_rng() if collective else [rng_state()]
        if not self.info.is_main:
            return None
        state = self.model.state_dict()
        if not parameters_finite(state):
            raise TrainingError(f"step {self.step}: parameters are not finite; last good checkpoint kept")
        payload = {
            "model": state,
            "optimizer": self.optimizer.state_dict(),
            "scheduler": self.scheduler.state_dict(),
            "step": self.step,
            "elapsed_s": self.elapsed_s + time.monotonic() - self._started,
            "rng": rng,
            "config": config_to_dict(self.cfg),
            "best_val": self.best_val,
        }
        path = save_checkpoint(self.run_dir / (name or f"step_{self.step:07d}.pt"), payload)
        if name is None:
            link_latest(path, self.run_dir / "last.pt")
            steps = step_checkpoints(self.run_dir)
            for old in steps[: len(steps) - self.cfg.train.keep_checkpoints]:  # [:-0] would keep them all
                old.unlink(missing_ok=True)
        return path

    # --- the loop -----------------------------------------------------------------------------------
    def _batches(self):
        per_epoch = self.sampler.batches_per_epoch
        epoch, skip = divmod(self.step, per_epoch)
        while True:
            self.sampler.set_epoch(epoch, skip)
            try:
                yield from self.loader
            except RuntimeError:  # DataLoader workers end on the terminal's Ctrl-C too: stop at this step
                if self._stop.signum is None:
                    raise
                return
            epoch, skip = epoch + 1, 0

    def train_step(self, batch) -> dict[str, float]:
        batch = batch.to(self.info.device)
        self.ddp.train()
        with _autocast(self.cfg, self.info.device):
            pred = self.ddp(batch.inputs)
        # the losses in fp32 outside autocast, as the code base computes them: the matching costs, box and
        # plan offsets and constraint hinges of a bf16 prediction would sit on a 0.06-0.12 m grid at 10-20 m
        try:
            losses = self.criterion(pred.float32(), batch.targets)
        except NonFiniteLossError as e:  # the criterion stops on a non-finite total, naming the term
            raise TrainingError(f"step {self.step}: {e}") from None
        total = losses["total"]
        self.optimizer.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.cfg.train.grad_clip)
        self.step_lr = float(self.optimizer.param_groups[0]["lr"])  # the lr this step used (logged with it)
        self.optimizer.step()
        self.scheduler.step()
        self.step += 1
        return {k: float(v.detach()) for k, v in losses.items()}

    def _log_losses(self, losses: dict[str, float]) -> None:
        """One JSON line per optimizer step in RUN_DIR/losses.jsonl (rank 0; appended on resume)."""
        if self.info.is_main:
            with open(self.run_dir / "losses.jsonl", "a") as f:
                f.write(json.dumps({"step": self.step, "time": round(time.time(), 3), **losses}) + "\n")

    def _progress(self) -> float:
        budget = self.cfg.train.time_budget_s
        return min((self.elapsed_s + time.monotonic() - self._started) / budget, 1.0) if budget > 0 else 0.0

    def _stop_on_time(self, started: float) -> bool:
        budget = self.cfg.train.time_budget_s
        spent = self.elapsed_s + time.monotonic() - started
        flag = torch.tensor([1.0 if budget > 0 and spent > budget else 0.0])
        if self.info.enabled:
            dist.broadcast(flag, src=0)
        return bool(flag.item())

    def fit(self) -> TrainSummary:
        """Train to the end of the run. In one process the first Ctrl-C or SIGTERM stops the run at the end
        of the step under way: a checkpoint is saved there (the periodic kind) and TrainingInterrupted raised.
        """
        from tqdm import tqdm

        from vad.train.validate import validate

        started = self._started = time.monotonic()
        first_step = self.step
        losses: dict[str, float] = {}
        if self.step >= self.total_steps:  # resumed at its end
            return self._summary(first_step, started, 0.0, losses)
        bar = tqdm(total=self.total_steps if self.total_steps < 10**7 else None, initial=self.step,
                   disable=not self.progress, desc="train", dynamic_ncols=True)
        # with many processes the signals are not deferred: the ranks would see them at different steps
        stop = self._stop if not self.info.enabled else nullcontext()
        train_s, saved_at = 0.0, -1
        with stop, bar:
            tick = time.monotonic()
            for batch in self._batches():
                if self.step >= self.total_steps or self._stop_on_time(started):
                    break
                t0 = time.monotonic()
                try:
                    losses = self.train_step(batch)
                except RuntimeError as e:
                    if _is_oom(e):
                        raise TrainingError(
                            f"step {self.step}: out of memory; lower train.batch_size or data.image_size"
                        ) from e
                    raise
                bar.update(1)
                self._log_losses(losses)
                if self.step % self.cfg.train.log_every == 0 or self.step == self.total_steps:
                    shown = {k: f"{v:.3g}" for k, v in losses.items()
                             if k in ("total", "plan_l1", "agent_cls", "map_pts", "motion_reg")}
                    bar.set_postfix(shown)
                    if self.writer is not None:
                        for k, v in losses.items():
                            self.writer.add_scalar(f"loss/{k}", v, self.step)
                        self.writer.add_scalar("lr", self.step_lr, self.step)
                        dt = max(time.monotonic() - t0, 1e-9)
                        self.writer.add_scalar("samples_per_s",
                                               self.cfg.train.batch_size * self.info.world_size / dt, self.step)
                train_s += time.monotonic() - tick  # data loading and the step; not validation, saving
                if self.cfg.train.val_every and self.step % self.cfg.train.val_every == 0:
                    self._validate(validate)
                if self.step % self.cfg.train.ckpt_every == 0:
                    self.save()
                    saved_at = self.step
                if self._stop.signum is not None:
                    break
                tick = time.monotonic()
            if self._stop.signum is not None:  # where the periodic checkpoint would be: resumes exactly
                if saved_at != self.step:
                    self.save()
                raise TrainingInterrupted(self.step, self.run_dir / "last.pt", self._stop.signum)
            bar.close()
            if self.step == first_step and (self.run_dir / "last.pt").exists():  # the time budget was spent
                return self._summary(first_step, started, 0.0, losses)
            self._validate(validate)  # a first signal from here on: the run ends as it would, saved
            self.save()
        barrier(self.info)
        summary = self._summary(first_step, started, train_s, losses)
        if self.writer is not None:
            self.writer.close()
        if self.info.is_main:
            (self.run_dir / "summary.json").write_text(json.dumps(summary.__dict__, indent=2))
        return summary

    def _summary(self, first_step: int, started: float, train_s: float, losses: dict) -> TrainSummary:
        samples = (self.step - first_step) * self.cfg.train.batch_size * self.info.world_size
        peak = torch.cuda.max_memory_allocated() / 2**20 if self.info.device.type == "cuda" else _peak_rss_mib()
        return TrainSummary(steps=self.step, seconds=time.monotonic() - started, last_losses=losses,
                            best_val=self.best_val, run_dir=str(self.run_dir),
                            samples_per_s=samples / max(train_s, 1e-9) if samples else 0.0,
                            world_size=self.info.world_size, peak_memory_mb=peak, start_step=first_step,
                            train_seconds=train_s)

    def _validate(self, validate) -> None:
        if not self.info.is_main:
            barrier(self.info)
            return
        metrics = validate(self.model, self.cfg, self.data_dir, self.info.device)
        barrier(self.info)
        if not metrics:
            return
        if self.writer is not None:
            for k, v in metrics.items():
                self.writer.add_scalar(f"val/{k}", v, self.step)
        key = "l2_3s"
        if key in metrics and math.isfinite(metrics[key]) and metrics[key] < self.best_val.get(key, math.inf):
            self.best_val = {**metrics, "step": self.step}
            self.save("best.pt", collective=False)


def train(cfg: Config, data_dir: str | Path, run_dir: str | Path, resume: bool = False,
          progress: bool = True) -> TrainSummary:
    trainer = Trainer(cfg, data_dir, run_dir, resume=resume, progress=progress)
    try:
        return trainer.fit()
    finally:
        shutdown(trainer.info)


def config_from_checkpoint(ckpt: dict, origin: str) -> Config:
    try:
        return config_from_dict(ckpt["config"], origin)
    except Exception as e:  # noqa: BLE001
        raise CheckpointError(f"{origin}: the saved config does not fit this version: {e}") from e


__all__ = ["Trainer", "TrainSummary", "TrainingError", "TrainingInterrupted", "train",
           "config_from_checkpoint"]
