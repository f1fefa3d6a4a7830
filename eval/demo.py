"""`vad demo`: the whole pipeline on the synthetic world, each stage through its own `vad` command.

    world (vad data synth) -> records (vad data convert) -> train two nano variants side by side, with and
    without ego status (vad train) -> predictions (vad predict) and the BASELINES below -> filtered plans,
    QP and NLP, on the predicted scene and on the GT ("oracle") scene (vad filter) -> report (vad eval)

Every stage writes its output atomically and is skipped when that output is already there, so re-running
reuses what exists (delete a file or folder to redo its stage). An output older than one of its inputs is made
again (predictions older than a checkpoint trained again, filtered plans older than those predictions); a
training run is not checked against its records: a rerun resumes it. What it reuses was made with the same
settings: the folder records them (SETTINGS_FILE: `--quick`, the `[demo]` section, the `--set` overrides
passed on), and a run with other settings stops before any stage instead of mixing them. `quick=True`
shrinks every stage to run in a few minutes for CI; its numbers mean nothing and the output says so.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from eval.demo_config import DemoConfig

REPO = Path(__file__).resolve().parents[1]
SETTINGS_FILE = "demo_settings.json"  # in the output folder: the settings its stages' outputs were made with
# planners without training, beside the models: the ego's past velocity held (the bar a learned planner
# must clear), the t0 ego-status velocity held (where the nano model's plan prior starts: what training adds is the difference),
# and the status's speed, acceleration and yaw rate held (what the ego status alone tells, without images)
BASELINES = ("constant_velocity", "status_velocity", "status_ctra")
VARIANTS = {
    "ego_status": ["model.use_ego_status=true"],
    "no_ego_status": ["model.plan_prior=none", "model.use_ego_status=false"],
}


class DemoError(RuntimeError):
    """A stage failed; the message names the stage and the command to rerun it alone."""


@dataclass
class DemoRun:
    out: Path
    cfg: DemoConfig
    quick: bool
    sets: list[str] = field(default_factory=list)  # user --set overrides passed to train
    timings_s: dict[str, float] = field(default_factory=dict)
    log: list[str] = field(default_factory=list)

    # --- plumbing ----------------------------------------------------------------------------------------
    def vad(self, stage: str, argv: list[str]) -> None:
        from vad.cli import main
        from vad.train.interrupt import Interrupted

        line = "vad " + " ".join(shlex.quote(a) for a in argv)
        print(f"\n[demo] {stage}: {line}", flush=True)
        self.log.append(line)
        t0 = time.monotonic()
        code = main(argv)
        self.timings_s[stage] = self.timings_s.get(stage, 0.0) + time.monotonic() - t0
        if code in (128 + signal.SIGINT, 128 + signal.SIGTERM):  # the command stopped on Ctrl-C or SIGTERM
            raise KeyboardInterrupt() if code == 128 + signal.SIGINT else Interrupted(signal.SIGTERM)
        if code:
            raise DemoError(f"stage '{stage}' failed (exit {code}); rerun it alone with: {line}")

    def skip(self, stage: str, path: Path, inputs: tuple[Path, ...] = ()) -> bool:
        """Whether `path` is there to reuse: made, and not before one of the `inputs` it was made from (an
        earlier stage redone since, e.g. a deleted run trained again: its later stages are redone too)."""
        if not path.exists():
            return False
        newer = [p for p in inputs if p.exists() and p.stat().st_mtime_ns > path.stat().st_mtime_ns]
        if newer:
            print(f"[demo] {stage}: {path} is older than {newer[0]}: made again", flush=True)
            return False
        print(f"[demo] {stage}: reusing {path}", flush=True)
        return True

    @property
    def preset(self) -> str:
        p = Path(self.cfg.preset)
        return str(p if p.is_absolute() else REPO / p)

    # --- stages --------------------------------------------------------------------------------------------
    def world(self) -> Path:
        world = self.out / "world"
        if not self.skip("world", world / "v1.0-synth"):
            scenes = self.cfg.quick_scenes if self.quick else self.cfg.scenes
            argv = ["data", "synth", "--out", str(world), "--scenes", str(scenes), "--seed", "0",
                    "--image-size", *map(str, self.cfg.image_size), "--workers", str(self.cfg.workers),
                    "--overwrite"]
            if self.quick:
                argv += ["--set", f"synth.scene_seconds={self.cfg.quick_scene_seconds}"]
            self.vad("world", argv)
        return world

    def records(self, world: Path) -> Path:
        records = self.out / "records"
        if not self.skip("records", records / "manifest.json", (world / "v1.0-synth",)):
            self.vad("records", ["data", "convert", "--dataroot", str(world), "--version", "v1.0-synth",
                                 "--out", str(records), "--overwrite"])
        return records

    def train(self, records: Path) -> dict[str, Path]:
        """Both variants, side by side in their own processes (the cores split between them: one torch
        thread each on 2 cores), so each gets the whole budget; a full run is bounded by time (the lr
        schedule follows the elapsed fraction). The first variant shows its progress bar; the other logs to
        RUN/train.log."""
        ckpts, jobs = {}, []
        for name, variant in VARIANTS.items():
            run = self.out / "runs" / name
            ckpts[name] = run / "last.pt"
            if self.skip(f"train {name}", run / "summary.json"):
                continue
            if self.quick:
                budget = [f"train.steps={self.cfg.quick_steps}", "train.ckpt_every=1000"]
            else:
                budget = [f"train.time_budget_s={self.cfg.train_minutes * 60}", "train.steps=0", "train.epochs=0",
                          "train.ckpt_every=200"]
            sets = [*variant, *budget, "train.val_max_samples=60", *self.sets]
            argv = ["train", "--config", self.preset, "--data", str(records), "--out", str(run)]
            if (run / "last.pt").exists():
                argv.append("--resume")  # an interrupted earlier demo: continue it
            jobs.append((name, run, argv + sum((["--set", s] for s in sets), [])))
        if jobs:
            self._train_side_by_side(jobs)
        return ckpts

    def _train_side_by_side(self, jobs: list[tuple[str, Path, list[str]]]) -> None:
        threads = max(1, (os.cpu_count() or 1) // len(jobs))
        env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
        t0 = time.monotonic()
        procs = []
        for i, (name, run, argv) in enumerate(jobs):
            argv = argv + ([] if i == 0 else ["--no-progress"])
            line = "vad " + " ".join(shlex.quote(a) for a in argv)
            where = "" if i == 0 else f"  (log: {run / 'train.log'})"
            print(f"\n[demo] train {name} ({threads} thread(s)): {line}{where}", flush=True)
            self.log.append(line)
            run.mkdir(parents=True, exist_ok=True)
            out = None if i == 0 else open(run / "train.log", "a")  # a resumed run's log follows the first's
            cmd = [sys.executable, "-c", "import sys; from vad.cli import main; sys.exit(main(sys.argv[1:]))", *argv]
            # in their own session: a Ctrl-C or SIGTERM reaches them once, from the demo (_stop_all), whether it
            # came to the terminal's process group or to the demo's process alone (which would leave them training)
            procs.append((name, line, subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT if out else None,
                                                       start_new_session=True), out))
        failed, codes = [], []
        try:
            codes = [proc.wait() for _, _, proc, _ in procs]
        except BaseException as e:  # Ctrl-C or SIGTERM (or another error) while they train: stop them first
            _stop_all([proc for _, _, proc, _ in procs], getattr(e, "signum", signal.SIGINT)
                      if isinstance(e, KeyboardInterrupt) else signal.SIGTERM)
            raise
        finally:
            for *_, out in procs:
                if out is not None:
                    out.close()
        for (name, line, _, _), code in zip(procs, codes, strict=True):
            if code:
                failed.append(f"'train {name}' (exit {code}); rerun it alone with: {line}")
        self.timings_s["train"] = self.timings_s.get("train", 0.0) + time.monotonic() - t0
        if failed:
            raise DemoError("stage " + "; ".join(failed))

    def predict(self, records: Path, ckpts: dict[str, Path]) -> dict[str, Path]:
        from eval.baselines import write_baseline_predictions

        preds = {}
        for name, ckpt in ckpts.items():
            preds[name] = self.out / f"preds_{name}.jsonl"
            if not self.skip(f"predict {name}", preds[name], (ckpt, records / "manifest.json")):
                self.vad(f"predict {name}", ["predict", "--ckpt", str(ckpt), "--data", str(records),
                                              "--split", "val", "--out", str(preds[name])])
        for planner in BASELINES:
            preds[planner] = self.out / f"preds_{planner}.jsonl"
            if not self.skip(f"baseline {planner}", preds[planner], (records / "manifest.json",)):
                n = write_baseline_predictions(records, "val", planner, preds[planner])
                print(f"[demo] baseline: {n} {planner} plans -> {preds[planner]}")
        return preds

    def filter(self, records: Path, main_preds: Path) -> dict[str, Path]:
        from eval.oracle import write_oracle_scenes

        oracle_scenes = self.out / "oracle_scenes.jsonl"
        if not self.skip("oracle scenes", oracle_scenes, (main_preds, records / "manifest.json")):
            write_oracle_scenes(main_preds, records, oracle_scenes)
        filtered = {}
        for backend in self.cfg.backends:
            for label, src, flag in ((f"filtered ({backend})", main_preds, "--preds"),
                                     (f"oracle scene + filter ({backend})", oracle_scenes, "--scenes")):
                stem = "filtered" if flag == "--preds" else "oracle"
                path = self.out / f"{stem}_{backend}.jsonl"
                filtered[label] = path
                if not self.skip(label, path, (src,)):
                    self.vad(label, ["filter", flag, str(src), "--out", str(path), "--backend", backend,
                                     "--workers", str(self.cfg.workers)])
        return filtered

    def report(self, records: Path, preds: dict[str, Path], filtered: dict[str, Path]) -> Path:
        report = self.out / "report"
        argv = ["eval", "--data", str(records), "--out", str(report)]
        labels = {"ego_status": "learned", "no_ego_status": "learned, no ego status",
                  "constant_velocity": "constant velocity", "status_velocity": "ego-status velocity held",
                  "status_ctra": "ego-status CTRA"}
        for name, path in preds.items():
            argv += ["--preds", f"{labels.get(name, name)}={path}"]
        for label, path in filtered.items():
            argv += ["--filtered", f"{label}={path}"]
        self.vad("report", argv)
        return report


def _stop_all(procs: list[subprocess.Popen], signum: int) -> None:
    """Pass the demo's interrupt on to the training processes and wait for them: each stops at the end of its
    step and saves a checkpoint that a rerun resumes (a further Ctrl-C is passed on too: they stop at once)."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signum)
    for proc in procs:
        while True:
            try:
                proc.wait()
                break
            except KeyboardInterrupt:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)


def demo_settings(cfg: DemoConfig, quick: bool, sets: list[str]) -> dict:
    """What a demo folder's outputs depend on, as SETTINGS_FILE holds it."""
    return {"quick": quick, "demo": json.loads(json.dumps(dataclasses.asdict(cfg))), "sets": list(sets)}


def _demo_output(name: str) -> bool:
    """Whether a name in a demo folder is one the demo (or a command it runs) writes there."""
    return (name.startswith(".") or name in ("world", "records", "runs", "report", "demo.json", SETTINGS_FILE)
            or any(name.startswith(p) and ".jsonl" in name for p in ("preds_", "filtered_", "oracle_")))


def check_settings(out: Path, settings: dict) -> None:
    """Record the settings in a new folder; in one made before, refuse other settings (DemoError)."""
    from vad.output_paths import output_problem

    problem = output_problem("--out", out, folder=True)
    if problem:
        raise DemoError(problem)
    path = out / SETTINGS_FILE
    if not path.exists():
        if out.is_dir() and any(out.iterdir()):
            foreign = sorted(p.name for p in out.iterdir() if not _demo_output(p.name))
            if foreign:  # another command's folder, or the user's: not written into
                raise DemoError(f"--out {out}: holds files the demo does not write ({', '.join(foreign[:5])}"
                                f"{', ...' if len(foreign) > 5 else ''}) and no {SETTINGS_FILE}: not a demo folder; "
                                "use another --out")
            # made before the settings were recorded
            print(f"[demo] warning: {out} has outputs but no {SETTINGS_FILE}: its stages are reused as they are, "
                  "with whatever settings made them", flush=True)
        try:
            out.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(settings, indent=2))
        except OSError as e:
            raise DemoError(f"--out {out}: cannot be written ({e.strerror or e})") from None
        return
    try:
        before = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise DemoError(f"{path}: not readable JSON ({e}); delete it or use another --out") from None
    if before == settings:
        return
    diff = [f"{k}: {before.get(k)!r} there, {settings[k]!r} now" for k in settings if before.get(k) != settings[k]]
    raise DemoError(f"{out} holds a demo made with other settings ({'; '.join(diff) or 'unknown fields'}): its "
                    "outputs would be reused as they are; use another --out, or delete the folder to start over")


def run_demo(out: str | Path, cfg: DemoConfig, quick: bool = False, sets: list[str] | None = None) -> DemoRun:
    started = time.monotonic()
    run = DemoRun(Path(out), cfg, quick, list(sets or []))
    check_settings(run.out, demo_settings(cfg, quick, run.sets))
    if quick:
        print("[demo] --quick: every stage shrunk to run in minutes; its numbers are NOT meaningful", flush=True)
    world = run.world()
    records = run.records(world)
    ckpts = run.train(records)
    preds = run.predict(records, ckpts)
    filtered = run.filter(records, preds["ego_status"])
    report = run.report(records, preds, filtered)
    run.timings_s["total"] = time.monotonic() - started
    (run.out / "demo.json").write_text(json.dumps(
        {"quick": quick, "timings_s": run.timings_s, "commands": run.log, "report": str(report)}, indent=2))
    minutes = run.timings_s["total"] / 60
    print(f"\n[demo] done in {minutes:.1f} min; report: {report}/report.md"
          + ("  (--quick: numbers not meaningful)" if quick else ""), flush=True)
    return run
