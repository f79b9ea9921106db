"""The campaign's runs: train each planned run, evaluate it, publish its summary, park it.

`runs_dir` is scratch; a run's summary (results/campaign/<run>/), its parked copy
(results/in_progress/<run>/) and the final checkpoint another experiment continues from
(results/campaign/<run>/final/) are what gets committed.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import yaml

from rl2_controller.checkpoint import load_checkpoint
from training import REPO
from training.evaluation.rollout import checkpoint_of
from training.evaluation.tables import algo_name, train_label
from training.experiments.campaign.plan import Experiment, RunSpec
from training.experiments.campaign.summary import write_summary
from training.experiments.campaign.tables import experiment_tables
from training.rl.logger import truncate_progress

# What a stopped run needs to go on elsewhere: the checkpoint (model, optimizer, counters, GRU
# state, RNG) and the learning curve so far, which write_summary() publishes; not snapshots/tb.
PARKED_FILES = ("checkpoints/last.pt", "progress.csv", "commands.txt")


class Campaign:
    """Plans, trains, evaluates, tabulates; `runs_dir` is scratch, the other dirs are committed.

    `parked_dir` (default: `in_progress/` beside `results_dir`) holds stopped runs carried over
    from another machine; `results_dir/<run>/final/` the finished runs that another experiment
    continues.
    """

    def __init__(
        self,
        experiments: list[Experiment],
        runs_dir: Path = REPO / "runs",
        results_dir: Path = REPO / "results" / "campaign",
        tables_dir: Path = REPO / "docs" / "results",
        parked_dir: Path | None = None,
    ) -> None:
        self.experiments = experiments
        self.runs_dir, self.results_dir, self.tables_dir = runs_dir, results_dir, tables_dir
        self.parked_dir = parked_dir or results_dir.parent / "in_progress"
        # Finished runs whose last checkpoint is committed: those another experiment continues,
        # and those of experiments that ask for it (`keep_final: true`).
        self.keeps_final = {
            s.waits_for.name for e in experiments for s in e.runs if s.waits_for is not None
        }
        self.keeps_final |= {s.name for e in experiments if e.keep_final for s in e.runs}
        # Run in train.py's process before it execs (ray_driver: die with the trial).
        self.child_preexec: Callable[[], None] | None = None

    # ------------------------------------------------------------------ state of one run
    def summary_dir(self, spec: RunSpec) -> Path:
        return self.results_dir / spec.name

    def final_dir(self, spec: RunSpec) -> Path:
        """Where a finished run keeps its last checkpoint (continued or `keep_final` runs)."""
        return self.summary_dir(spec) / "final"

    def _episodes(self, spec: RunSpec, eval_envs: int) -> list[dict]:
        """Committed per-condition episodes taken with `eval_envs` robots; others are stale."""
        f = self.summary_dir(spec) / "per_episode.json"
        episodes = json.loads(f.read_text()) if f.exists() else []
        return [r for r in episodes if len(r["return"]) == eval_envs]

    def evaluated(self, spec: RunSpec, eval_envs: int) -> set[str]:
        return {r["test"] for r in self._episodes(spec, eval_envs)}

    def status(self, spec: RunSpec, test: tuple[str, ...], eval_envs: int) -> str:
        """'done', 'evaluate' (budget spent), 'resume' (checkpoint below budget), 'start', or
        'wait' (it continues or fine-tunes a run that has not finished: training it alone would
        repeat that run's samples, or start from a model that is not there).
        """
        done = self.evaluated(spec, eval_envs)
        if set(test) <= done and (self.summary_dir(spec) / "summary.json").exists():
            return "done"
        ckpt = self.checkpoint(spec)
        if not ckpt.exists():
            if done:
                raise RuntimeError(
                    f"{spec.name}: needs evaluation on {sorted(set(test) - done)} "
                    f"but its checkpoint {ckpt} is gone; retrain it (delete its summary) or "
                    "restore the checkpoint"
                )
            base = spec.waits_for
            if base is not None and not (self.summary_dir(base) / "summary.json").exists():
                return "wait"
            if spec.init is not None and not checkpoint_of(self.final_dir(spec.init)).exists():
                raise RuntimeError(
                    f"{spec.name} fine-tunes {spec.init.name}, whose final checkpoint "
                    f"{checkpoint_of(self.final_dir(spec.init))} is not there; train that run "
                    "again (delete its summary) or restore the checkpoint"
                )
            return "start"
        data = load_checkpoint(ckpt)
        self._check_matches(spec, data, ckpt)
        c = data["counters"]
        spent = c["env_steps"] >= spec.steps or c["wall_s"] / 60.0 >= spec.max_minutes
        return "evaluate" if spent else "resume"

    def checkpoint(self, spec: RunSpec) -> Path:
        """runs/<run>/'s checkpoint, else the parked one, else the continued run's final one.

        runs/<run>/'s (missing) path when none of them exists.
        """
        local = checkpoint_of(self.runs_dir / spec.name)
        others = [self.parked_dir / spec.name]
        if spec.base is not None:
            others.append(self.final_dir(spec.base))
        if not local.exists():
            for ckpt in map(checkpoint_of, others):
                if ckpt.exists():
                    return ckpt
        return local

    def source(self, spec: RunSpec) -> str:
        """'' if the run trains in runs/<run>/, else where its checkpoint comes from."""
        ckpt = self.checkpoint(spec)
        if ckpt.is_relative_to(self.parked_dir):
            return "parked"
        if spec.base is not None and ckpt.is_relative_to(self.final_dir(spec.base)):
            return f"from {spec.base.name}"
        return ""

    def park(self, spec: RunSpec) -> Path | None:
        """Copy a stopped run to the parked dir; None if runs/<run>/ holds no checkpoint."""
        src, dst = self.runs_dir / spec.name, self.parked_dir / spec.name
        ckpt = checkpoint_of(src)
        if not ckpt.exists():
            return None
        data = load_checkpoint(ckpt)
        self._check_matches(spec, data, ckpt)
        shutil.rmtree(dst, ignore_errors=True)
        _copy_run(src, dst, upto_iteration=data["counters"]["iteration"])
        return dst

    def park_stopped(self, only: list[str] | None = None) -> list[Path]:
        """Park the plan's stopped runs; keep finished runs' final checkpoints."""
        out = []
        for _, spec, state in self.plan(only):
            if state in ("resume", "evaluate"):
                d = self.park(spec)
            elif state == "done" and spec.name in self.keeps_final:
                d = self.keep_final(spec)
            else:
                d = None
            if d is not None:
                out.append(d)
        return out

    def keep_final(self, spec: RunSpec) -> Path | None:
        """Copy a finished run's checkpoint and curve to final_dir.

        None if they are there already or runs/<run>/ has no checkpoint at the budget.
        """
        src, dst = self.runs_dir / spec.name, self.final_dir(spec)
        ckpt = checkpoint_of(src)
        if checkpoint_of(dst).exists() or not ckpt.exists():
            return None
        data = load_checkpoint(ckpt)
        self._check_matches(spec, data, ckpt)
        if data["counters"]["env_steps"] < spec.steps:
            return None
        _copy_run(src, dst, upto_iteration=data["counters"]["iteration"])
        return dst

    def _unpark(self, spec: RunSpec) -> None:
        """Fill an empty runs/<run>/ from its parked copy or the continued run's final one."""
        src, dst = self.checkpoint(spec).parent.parent, self.runs_dir / spec.name
        if src == dst:
            return
        print(f"[campaign] restore {spec.name} from {src}", flush=True)
        _copy_run(src, dst)
        if spec.base is not None and src == self.final_dir(spec.base):
            iteration = load_checkpoint(self.checkpoint(spec))["counters"]["iteration"]
            with (dst / "commands.txt").open("a") as f:
                f.write(
                    f"# continued from {spec.base.name} at iteration {iteration}: "
                    f"train.py --resume runs/{spec.name} --steps {spec.steps}\n"
                )

    @staticmethod
    def _check_matches(spec: RunSpec, data: dict, ckpt: Path) -> None:
        """A run directory must hold the run the campaign means, not another one by that name."""
        found = (
            algo_name(data),
            train_label(data),
            data["metadata"]["seed"],
            data["metadata"]["actuator"],
        )
        wanted = (spec.algo, spec.train_label, spec.seed, spec.actuator)
        if found != wanted:
            raise RuntimeError(
                f"{ckpt} holds (algo, train, seed, actuator) = {found}, the campaign expects "
                f"{wanted}; move that run directory away"
            )

    # ------------------------------------------------------------------ actions
    def train(self, spec: RunSpec, resume: bool, deadline: float | None) -> bool:
        """Run train.py until the budget is spent; False if stopped early (deadline, Ctrl-C)."""
        run_dir = self.runs_dir / spec.name
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        if resume:
            cmd = [
                sys.executable,
                str(REPO / "training" / "train.py"),
                "--resume",
                str(run_dir),
                "--steps",
                str(spec.steps),
                "--max-minutes",
                str(spec.max_minutes),
                "--no-progress",
            ]
        else:
            config_file = None
            if spec.overrides():
                config_file = self.runs_dir / f"{spec.name}.overrides.yaml"
                config_file.write_text(yaml.safe_dump(spec.overrides(), sort_keys=False))
            cmd = spec.train_command(run_dir, config_file)
            if spec.init is not None:
                cmd += ["--init-from", str(checkpoint_of(self.final_dir(spec.init)))]
            run_dir.mkdir(parents=True, exist_ok=True)
            (run_dir / "commands.txt").write_text(" ".join(["python", *cmd[1:]]) + "\n")
        print(f"[campaign] {'resume' if resume else 'start'} {spec.name}", flush=True)
        with (self.runs_dir / f"{spec.name}.log").open("a") as log:
            log.write(f"\n$ {' '.join(cmd)}\n")
            log.flush()
            proc = subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, cwd=REPO, preexec_fn=self.child_preexec
            )
            try:
                while proc.poll() is None:
                    if deadline is not None and time.monotonic() > deadline:
                        print(f"[campaign] deadline: stopping {spec.name} (checkpoint saved)")
                        proc.send_signal(signal.SIGTERM)  # the runner saves on SIGTERM
                        proc.wait()
                        return False
                    time.sleep(1.0)
            except KeyboardInterrupt as exc:
                if isinstance(exc, Terminated):
                    proc.send_signal(signal.SIGTERM)  # only the driver got it; pass it on
                proc.wait()  # a Ctrl-C reached it too; either way it is saving its checkpoint
                raise
        if proc.returncode != 0:
            raise RuntimeError(f"{spec.name}: train.py exited {proc.returncode}; see its log")
        return True

    def summarize(self, spec: RunSpec, test: tuple[str, ...], eval_envs: int) -> None:
        """Evaluate the conditions not yet evaluated and (re)write the run's committed summary."""
        kept = self._episodes(spec, eval_envs)
        run_dir, out = self.runs_dir / spec.name, self.summary_dir(spec)
        write_summary(spec, run_dir, out, test, eval_envs, kept)

    def re_evaluate(self, only: list[str] | None = None) -> list[str]:
        """Evaluate finished runs again on all their conditions (after a change to the evaluation),
        from runs/<run>/ or their kept final checkpoint; returns the names of those re-evaluated.
        """
        done = []
        for exp, spec, state in self.plan(only):
            if state != "done":
                continue
            sources = [self.runs_dir / spec.name, self.final_dir(spec)]
            source = next((d for d in sources if checkpoint_of(d).exists()), None)
            if source is None:
                print(f"[campaign] {spec.name}: no checkpoint kept, its evaluation stays as it is")
                continue
            write_summary(spec, source, self.summary_dir(spec), self.tests_of(spec),
                          exp.eval_envs, [])  # fmt: skip
            done.append(spec.name)
        return done

    # ------------------------------------------------------------------ driver
    def tests_of(self, spec: RunSpec) -> tuple[str, ...]:
        """Test conditions of every experiment the run belongs to."""
        return tuple(
            dict.fromkeys(
                t for e in self.experiments for s in e.runs if s.name == spec.name for t in e.test
            )
        )

    def plan(self, only: list[str] | None = None) -> list[tuple[Experiment, RunSpec, str]]:
        seen: set[str] = set()
        out = []
        for exp in self.experiments:
            if only and exp.name not in only:
                continue
            for spec in exp.runs:
                if spec.name in seen:  # shared between experiments (e.g. rr and the ablation)
                    continue
                seen.add(spec.name)
                out.append((exp, spec, self.status(spec, self.tests_of(spec), exp.eval_envs)))
        return out

    def run(
        self,
        only: list[str] | None = None,
        max_runs: int | None = None,
        stop_after_minutes: float | None = None,
    ) -> list[str]:
        """Work through the plan; returns the names of the runs whose summary was written."""
        deadline = (
            None if stop_after_minutes is None else time.monotonic() + 60 * stop_after_minutes
        )
        trained, finished = 0, []
        for exp, spec, _ in self.plan(only):
            test = self.tests_of(spec)
            state = self.status(spec, test, exp.eval_envs)  # its base may have just finished
            if state == "done":
                continue
            if state == "wait":
                print(f"[campaign] {spec.name} waits for {spec.waits_for.name}", flush=True)
                continue
            if state in ("start", "resume"):
                if max_runs is not None and trained >= max_runs:
                    continue  # finished runs further down still get evaluated
                if deadline is not None and time.monotonic() > deadline:
                    break
            self._unpark(spec)  # only a run about to be trained or evaluated
            if state in ("start", "resume"):
                trained += 1
                if not self.train(spec, resume=state == "resume", deadline=deadline):
                    print("[campaign] to go on on another machine: campaign.py --park, commit")
                    break
                if self.status(spec, test, exp.eval_envs) != "evaluate":
                    raise RuntimeError(f"{spec.name}: train.py ended before the budget was spent")
            self.summarize(spec, test, exp.eval_envs)
            shutil.rmtree(self.parked_dir / spec.name, ignore_errors=True)  # summary replaces it
            if spec.name in self.keeps_final:
                self.keep_final(spec)
            finished.append(spec.name)
        return finished

    def tables(self) -> list[Path]:
        """docs/results/<experiment>/: tables and learning curves from committed summaries only."""
        written = [experiment_tables(exp, self.summary_dir, self.tables_dir)
                   for exp in self.experiments]  # fmt: skip
        return [path for path in written if path is not None]


def _copy_run(src: Path, dst: Path, upto_iteration: int | None = None) -> None:
    """Copy PARKED_FILES; with `upto_iteration`, drop curve rows logged after that checkpoint
    (a hard kill can leave some, and the resumed run repeats them).
    """
    for rel in PARKED_FILES:
        if (src / rel).exists():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src / rel, dst / rel)
    if upto_iteration is not None:
        truncate_progress(dst / "progress.csv", upto_iteration)


class Terminated(KeyboardInterrupt):
    """SIGTERM to the driver (`kill`, a batch scheduler, a session's end): stop like Ctrl-C.

    A background job started from a script ignores SIGINT, and a SIGTERM reaches only the driver,
    not its training process; the driver passes it on so the run saves its checkpoint.
    """


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()
