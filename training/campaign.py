"""The thesis's comparisons as one re-runnable command (issue 7).

Each experiment of training/configs/campaign.yaml is one training condition, a few algorithms and
seeds, and one step budget shared by all of them. For every run, in priority order, the driver
  1. skips it if its summary is already committed under results/campaign/<run>/;
  2. otherwise resumes runs/<run>/ if a checkpoint is there, or starts it with training/train.py
     (one training process at a time, its output appended to runs/<run>.log);
  3. when the budget is spent, evaluates the run on the experiment's test conditions and writes
     the summary: summary.json (config, steps, wall-clock), curve.csv (learning curve) and
     per_episode.json (every evaluation episode, from which the tables are rebuilt).
Then it rebuilds docs/results/<experiment>/ (table.md, training_progress.md, CSVs, learning-curve
PNGs) from the committed summaries alone, so anyone can regenerate the published tables.

    python training/campaign.py                       # run what is missing, then the tables
    python training/campaign.py --list                # done / partial / missing per run
    python training/campaign.py --only rr --max-runs 1 --stop-after-minutes 170
    python training/campaign.py --tables              # tables and plots only, no training
    python training/campaign.py --ray [--address auto]  # each run a Ray Tune trial (CLUSTER.md)

Ctrl-C, a SIGTERM to the driver (`kill`) or the --stop-after-minutes deadline stops the training
process, which saves a checkpoint; the next invocation resumes it. `runs/` is scratch that does not
leave the machine; to go on elsewhere (a fresh clone, another cluster node), `--park` copies each
stopped run's checkpoint and learning curve to results/in_progress/<run>/ (~1 MB a run, to
commit), and the driver resumes from there when runs/<run>/ is missing. A finished run's summary
replaces its parked copy.

    python training/campaign.py --park                # after a stop: carry the runs elsewhere

An experiment can continue another one with a larger budget (`continues:`, e.g. FI 0.1 trained
2.5x longer, as the thesis did): its runs resume the other experiment's finished runs, whose
final checkpoint is kept for that purpose in results/campaign/<run>/final/, instead of training
the first part again. The schedules depend on samples seen, not on the budget, so a continued run
is the same as one started with the larger budget. `keep_final: true` keeps an experiment's final
checkpoints in the same place even before anything continues it.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import signal
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from rl2_controller.checkpoint import code_version, load_checkpoint
from training import evaluate
from training.config import (
    ConfigError,
    check_range,
    non_negative_int,
    one_line,
    positive_float,
)
from training.train import ACTUATORS, FRICTIONS, TERRAINS

REPO = Path(__file__).resolve().parent.parent
DEFAULT_CONFIG = REPO / "training" / "configs" / "campaign.yaml"
THESIS_TABLES = REPO / "training" / "configs" / "thesis_tables.yaml"
CURVE_COLUMNS = (
    "iteration",
    "env_steps",
    "wall_s",
    "steps_per_s",
    "episode_return",
    "lin_vel_error_m_s",
    "fall_rate",
)
# What a stopped run needs to go on elsewhere: the checkpoint (model, optimizer, counters, GRU
# state, RNG) and the learning curve so far, which summarize() publishes. Not the snapshots or tb/.
PARKED_FILES = ("checkpoints/last.pt", "progress.csv", "commands.txt")
RESET_SUFFIX = "-reset"  # algorithm name suffix: GRU state reset at every episode (no RL²)
# training_progress.md: where each run stood at each quarter of its budget, as the median over
# the logged iterations up to there (one iteration's return averages the few episodes it ended).
PROGRESS_FRACTIONS = (0.25, 0.5, 0.75, 1.0)
PROGRESS_WINDOW = 30


@dataclass(frozen=True)
class RunSpec:
    """One training run: an algorithm, a training condition and a seed, with its budget."""

    algo: str  # as evaluate.algo_name names it: ppo, ppo-rnn-concat, ppo-sensor, ...-reset
    train: str  # friction condition
    terrain: str  # "flat" or a rough terrain
    seed: int
    steps: int
    max_minutes: float
    config: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    tag: str = ""  # run-name part of an experiment that trains a condition again (e.g. "long")
    # The finished run of a shorter experiment that this one goes on from (`continues:`).
    base: RunSpec | None = field(default=None, compare=False, hash=False)
    # What the policy trains with; the v1 experiments used the ideal PD (train.ACTUATORS).
    actuator: str = "ideal_pd"

    @property
    def name(self) -> str:
        friction = self.train.lower() if self.train in ("RR", "RI") else f"fi{self.train}"
        ground = "" if self.terrain == "flat" else f"_{self.terrain}"
        tag = f"_{self.tag}" if self.tag else ""
        return f"{self.algo.replace('-', '_')}_{friction}{ground}{tag}_s{self.seed}"

    @property
    def train_label(self) -> str:
        """evaluate.train_label of the finished run."""
        return self.terrain if self.terrain != "flat" else self.train

    def train_command(self, run_dir: Path, config_file: Path | None) -> list[str]:
        algo = self.algo.removesuffix(RESET_SUFFIX)
        cmd = [
            sys.executable,
            str(REPO / "training" / "train.py"),
            "--algo",
            algo,
            "--friction",
            self.train,
            "--seed",
            str(self.seed),
            "--steps",
            str(self.steps),
            "--max-minutes",
            str(self.max_minutes),
            "--out",
            str(run_dir),
            "--actuator",
            self.actuator,
            "--no-progress",
        ]
        if self.terrain != "flat":
            cmd += ["--terrain", self.terrain]
        if config_file is not None:
            cmd += ["--config", str(config_file)]
        return cmd

    def overrides(self) -> dict[str, Any]:
        """YAML overrides for train.py --config: the experiment's plus the reset variant's."""
        out = json.loads(json.dumps(self.config))  # deep copy of plain data
        if self.algo.endswith(RESET_SUFFIX):
            out.setdefault("model", {})["rl2_carry_hidden"] = False
        return out


@dataclass(frozen=True)
class Experiment:
    name: str
    thesis_table: str
    runs: tuple[RunSpec, ...]
    test: tuple[str, ...]
    eval_envs: int
    # Commit each finished run's last checkpoint (results/campaign/<run>/final/), so that a later
    # experiment can continue it, or a later session evaluate it, without training it again.
    keep_final: bool = False


def load_campaign(path: Path = DEFAULT_CONFIG) -> list[Experiment]:
    """Experiments in priority order; runs seed-major within each (every algo of seed 0 first).

    A file that is not a campaign (bad YAML, a missing key, a value of the wrong type or out of
    range) is a ConfigError naming the experiment, key and value, never a traceback.
    """
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"malformed YAML in {path}: {one_line(exc)}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("experiments") or [], list):
        raise ConfigError(f"{path}: a campaign is a mapping of defaults and a list of experiments")
    try:
        experiments = _experiments(path, data)
    except KeyError as exc:
        raise ConfigError(f"{path}: an experiment lacks the key {exc}") from exc
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{path}: {exc}") from exc
    for exp in experiments:
        for spec in exp.runs:
            check_range(f"{path}: {exp.name}: steps", spec.steps, 0)
            check_range(f"{path}: {exp.name}: max_minutes", spec.max_minutes, 0)
        check_range(f"{path}: {exp.name}: eval_envs", exp.eval_envs, 0)
    return experiments


def _experiments(path: Path, data: dict) -> list[Experiment]:
    unknown = set(data) - {"defaults", "experiments"}
    if unknown:
        raise ConfigError(f"{path}: unknown top-level keys {sorted(unknown)}")
    defaults = data.get("defaults") or {}
    known = {
        "name",
        "thesis_table",
        "train",
        "terrain",
        "algos",
        "seeds",
        "steps",
        "max_minutes",
        "eval_envs",
        "test",
        "config",
        "continues",
        "run_tag",
        "keep_final",
        "actuator",
    }
    experiments: list[Experiment] = []
    for raw in data.get("experiments") or []:
        e = {**defaults, **raw}
        if set(e) - known:
            raise ConfigError(f"{path}: experiment {e.get('name')}: unknown keys {set(e) - known}")
        train, terrain = str(e["train"]), str(e.get("terrain", "flat"))
        if train not in FRICTIONS:
            raise ConfigError(f"{path}: {e['name']}: train {train!r} not in {FRICTIONS}")
        if terrain not in TERRAINS:
            raise ConfigError(f"{path}: {e['name']}: terrain {terrain!r} not in {TERRAINS}")
        test = tuple(str(t) for t in e["test"])
        bad = [t for t in test if t not in evaluate.CONDITIONS]
        if bad:
            raise ConfigError(f"{path}: {e['name']}: unknown test conditions {bad}")
        for algo in e["algos"]:
            if algo.removesuffix(RESET_SUFFIX) not in evaluate.ALGO_LABEL:
                raise ConfigError(f"{path}: {e['name']}: unknown algorithm {algo!r}")
        actuator = str(e.get("actuator", "ideal_pd"))
        if actuator not in ACTUATORS:
            raise ConfigError(f"{path}: {e['name']}: actuator {actuator!r} not in {ACTUATORS}")
        bases = _bases(path, e, experiments, train, terrain)
        runs = tuple(
            RunSpec(
                algo,
                train,
                terrain,
                int(seed),
                int(e["steps"]),
                _finite(float(e["max_minutes"]), "max_minutes"),
                e.get("config") or {},
                str(e.get("run_tag", "")),
                bases.get((algo, int(seed))),
                actuator,
            )
            for seed in e["seeds"]
            for algo in e["algos"]
        )
        experiments.append(
            Experiment(
                e["name"],
                str(e.get("thesis_table", "")),
                runs,
                test,
                int(e["eval_envs"]),
                bool(e.get("keep_final", False)),
            )
        )
    return experiments


def _finite(value: float, key: str) -> float:
    if not math.isfinite(value):
        raise ConfigError(f"{key}={value!r}: expected a finite number")
    return value


def _bases(
    path: Path, e: dict, earlier: list[Experiment], train: str, terrain: str
) -> dict[tuple[str, int], RunSpec]:
    """(algo, seed) -> the run of the experiment that `e` continues; {} if it continues none."""
    if "continues" not in e:
        return {}
    name = e["name"]
    base = next((x for x in earlier if x.name == e["continues"]), None)
    if base is None:
        raise ConfigError(f"{path}: {name}: continues {e['continues']!r}, no earlier experiment")
    first = base.runs[0]
    if (first.train, first.terrain) != (train, terrain):
        raise ConfigError(f"{path}: {name}: must train on what {base.name} trains on")
    if not e.get("run_tag"):
        raise ValueError(
            f"{path}: {name}: needs a run_tag to name its runs apart from {base.name}'s"
        )
    if int(e["steps"]) <= first.steps:
        raise ConfigError(f"{path}: {name}: steps must exceed {base.name}'s {first.steps}")
    if (e.get("config") or {}) != first.config:
        raise ConfigError(f"{path}: {name}: config must equal {base.name}'s, which it resumes")
    return {(s.algo, s.seed): s for s in base.runs}


def thesis_table_md(table: str, algos: tuple[str, ...], tests: tuple[str, ...]) -> str:
    """The thesis's numbers for the same rows and algorithms, as a Markdown table ('' if none)."""
    facts = yaml.safe_load(THESIS_TABLES.read_text()) or {}
    data = facts.get(table)
    if not data:
        return ""
    cols = [a for a in evaluate.ALGO_ORDER if a in algos and a in data]
    first = "FI" if all(t in FRICTIONS for t in tests) else "terrain"
    minutes = facts["minutes_per_seed"][table]
    per_seed = f"~{minutes} min" if minutes < 180 else f"~{minutes / 60:.0f} h"
    lines = [
        f"**Thesis, Table {table}** (10 seeds, {per_seed} per seed on an RTX 4090)\n",
        "| " + " | ".join([first, *(evaluate.ALGO_LABEL[a] for a in cols)]) + " |",
        "|" + "---|" * (len(cols) + 1),
    ]
    for t in tests:
        cells = [f"{data[a][t][0]:.2f} ± {data[a][t][1]:.2f}" if t in data[a] else "–"
                 for a in cols]  # fmt: skip
        lines.append("| " + " | ".join([t, *cells]) + " |")
    return "\n".join(lines) + "\n\n**Ours**\n"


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
        self.keeps_final = {s.base.name for e in experiments for s in e.runs if s.base is not None}
        self.keeps_final |= {s.name for e in experiments if e.keep_final for s in e.runs}
        # Run in train.py's process before it execs (training/ray_campaign.py: die with the trial).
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
        'wait' (it continues a run that has not finished: training it alone would repeat that).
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
            base = spec.base
            if base is not None and not (self.summary_dir(base) / "summary.json").exists():
                return "wait"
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
        local = evaluate.checkpoint_of(self.runs_dir / spec.name)
        others = [self.parked_dir / spec.name]
        if spec.base is not None:
            others.append(self.final_dir(spec.base))
        if not local.exists():
            for ckpt in map(evaluate.checkpoint_of, others):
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
        ckpt = evaluate.checkpoint_of(src)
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
        ckpt = evaluate.checkpoint_of(src)
        if evaluate.checkpoint_of(dst).exists() or not ckpt.exists():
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
            evaluate.algo_name(data),
            evaluate.train_label(data),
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
        run_dir = self.runs_dir / spec.name
        data = load_checkpoint(evaluate.checkpoint_of(run_dir))
        out = self.summary_dir(spec)
        out.mkdir(parents=True, exist_ok=True)
        old = self._episodes(spec, eval_envs)
        missing = [t for t in test if t not in {r["test"] for r in old}]
        print(f"[campaign] evaluate {spec.name} on {missing}", flush=True)
        torch.set_num_threads(1)
        new = evaluate.evaluate_runs([run_dir], missing, eval_envs, log=False)
        for r in new:
            r["run"] = spec.name
        episodes = old + evaluate.results_to_json(new)
        (out / "per_episode.json").write_text(json.dumps(episodes))
        with (run_dir / "progress.csv").open() as f, (out / "curve.csv").open("w") as g:
            w = csv.DictWriter(g, fieldnames=CURVE_COLUMNS, extrasaction="ignore")
            w.writeheader()
            w.writerows(csv.DictReader(f))
        meta, c = data["metadata"], data["counters"]
        commands = run_dir / "commands.txt"
        summary = {
            "run": spec.name,
            "algo": spec.algo,
            "train": spec.train,
            "terrain": spec.terrain,
            "seed": spec.seed,
            "step_budget": spec.steps,
            "env_steps": c["env_steps"],
            "iterations": c["iteration"],
            "wall_clock_s": round(c["wall_s"], 1),
            "actuator": meta["actuator"],
            "code_version": meta["code_version"],
            "eval_code_version": code_version(),
            "eval_envs": eval_envs,
            "command": commands.read_text().strip() if commands.exists() else None,
            "machine": "2 shared CPU cores, no GPU",
            "evaluation": {
                r["test"]: {m: round(float(np.mean(r[m])), 4) for m in evaluate.METRICS}
                for r in episodes
            },
            "train_config": data["train_config"],
        }
        (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")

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
                print(f"[campaign] {spec.name} waits for {spec.base.name}", flush=True)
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
        written = []
        for exp in self.experiments:
            results, curves = [], defaultdict(list)
            runs = 0
            for spec in exp.runs:
                d = self.summary_dir(spec)
                if not (d / "summary.json").exists():
                    continue
                runs += 1
                items = json.loads((d / "per_episode.json").read_text())
                results += evaluate.results_from_json([r for r in items if r["test"] in exp.test])
                label = evaluate.ALGO_LABEL.get(spec.algo, spec.algo)
                curves[label].append(d / "curve.csv")
            if not results:
                continue
            out = self.tables_dir / exp.name
            legend = evaluate.table_legend(exp.eval_envs, 1, evaluate.EVAL_SEED)
            text = evaluate.write_tables(results, out, legend, episodes=False)
            algos = tuple(dict.fromkeys(spec.algo for spec in exp.runs))
            thesis = thesis_table_md(exp.thesis_table, algos, exp.test)
            (out / "table.md").write_text(self._header(exp, runs) + "\n" + thesis + text)
            progress = {  # one column per run, grouped by algorithm
                f"{evaluate.ALGO_LABEL.get(spec.algo, spec.algo)} s{spec.seed}": (
                    self.summary_dir(spec) / "curve.csv"
                )
                for spec in sorted(exp.runs, key=lambda r: (algos.index(r.algo), r.seed))
                if (self.summary_dir(spec) / "summary.json").exists()
            }
            (out / "training_progress.md").write_text(
                training_progress_md(progress, exp.runs[0].steps, exp.name)
            )
            for metric, x_key, png in (
                ("episode_return", "env_steps", "learning_curves.png"),
                ("episode_return", "wall_s", "learning_curves_wall.png"),
                ("lin_vel_error_m_s", "env_steps", "tracking_error.png"),
            ):
                groups = {
                    k: [evaluate.learning_curve(p, metric, x_key) for p in v]
                    for k, v in curves.items()
                }
                evaluate.plot_curves(groups, out / png, metric, x_key)
            written.append(out / "table.md")
        return written

    def _header(self, exp: Experiment, runs: int) -> str:
        rows = []
        for spec in exp.runs:
            f = self.summary_dir(spec) / "summary.json"
            if f.exists():
                s = json.loads(f.read_text())
                rows.append(
                    f"| {spec.name} | {s['env_steps'] / 1e6:.1f} M | "
                    f"{s['wall_clock_s'] / 60:.0f} min | {s['code_version']} |"
                )
        ground = "" if exp.runs[0].terrain == "flat" else f" on {exp.runs[0].terrain} terrain"
        return (
            f"# Experiment {exp.name} (thesis Table {exp.thesis_table}): train "
            f"{exp.runs[0].train}{ground}\n\n{runs} of {len(exp.runs)} runs finished. Regenerate "
            "with `python training/campaign.py --tables`.\n\n"
            "| run | samples | wall-clock | code |\n|---|---|---|---|\n" + "\n".join(rows) + "\n"
        )


def training_progress_md(
    curves: dict[str, Path], budget: int, name: str, window: int = PROGRESS_WINDOW
) -> str:
    """Median training return / falls per episode of each run at each quarter of the budget: the
    final evaluation alone does not say whether a run was still climbing when its budget ran out.
    """
    logged = [list(csv.DictReader(path.open())) for path in curves.values()]
    rows = []
    for fraction in PROGRESS_FRACTIONS:
        cells, iteration = [], None
        for data in logged:
            upto = [r for r in data if float(r["env_steps"]) <= fraction * budget]
            # A quarter can fall between two logged iterations: the one just before it counts.
            if not upto or float(upto[-1]["env_steps"]) < fraction * budget * 0.99:
                cells.append("–")  # the run (its logged curve) does not reach this far
                continue
            last = upto[-window:]
            iteration = iteration or int(last[-1]["iteration"])
            ret, falls = (
                np.nanmedian([float(r[k]) if r[k] else np.nan for r in last])
                for k in ("episode_return", "fall_rate")
            )
            cells.append(f"{ret:.1f} / {falls:.2f}")
        where = f"{fraction * budget / 1e6:.1f} M" + (f" (it. {iteration})" if iteration else "")
        rows.append(f"| {where} | " + " | ".join(cells) + " |")
    return (
        f"# Experiment {name}: training progress\n\n"
        f"Median training return / falls per episode over the {window} logged iterations up to"
        " each quarter of the budget (`results/campaign/<run>/curve.csv`). Regenerate with"
        " `python training/campaign.py --tables`.\n\n"
        "| samples | "
        + " | ".join(curves)
        + " |\n|---|"
        + "---|" * len(curves)
        + "\n"
        + "\n".join(rows)
        + "\n"
    )


def _copy_run(src: Path, dst: Path, upto_iteration: int | None = None) -> None:
    """Copy PARKED_FILES; with `upto_iteration`, drop curve rows logged after that checkpoint
    (a hard kill can leave some, and the resumed run repeats them).
    """
    for rel in PARKED_FILES:
        if (src / rel).exists():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src / rel, dst / rel)
    if upto_iteration is not None:
        _trim_curve(dst / "progress.csv", upto_iteration)


def _trim_curve(path: Path, last_iteration: int) -> None:
    """Drop progress.csv rows logged after the checkpoint's iteration."""
    if not path.exists():
        return
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        fields, rows = reader.fieldnames, list(reader)
    kept = [r for r in rows if int(r["iteration"]) <= last_iteration]
    if len(kept) < len(rows):
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(kept)


class Terminated(KeyboardInterrupt):
    """SIGTERM to the driver (`kill`, a batch scheduler, a session's end): stop like Ctrl-C.

    A background job started from a script ignores SIGINT, and a SIGTERM reaches only the driver,
    not its training process; the driver passes it on so the run saves its checkpoint.
    """


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    p.add_argument("--only", nargs="+", default=None, help="experiment names")
    p.add_argument(
        "--max-runs",
        type=non_negative_int,
        default=None,
        help="train at most N runs (0: only evaluate finished ones)",
    )
    p.add_argument(
        "--stop-after-minutes",
        type=positive_float,
        default=None,
        help="stop (checkpointing) the training run in progress after this long",
    )
    p.add_argument("--list", action="store_true", help="print the plan and exit")
    p.add_argument("--tables", action="store_true", help="only rebuild tables and plots")
    p.add_argument(
        "--park",
        action="store_true",
        help="copy stopped runs to results/in_progress/ and the final checkpoints of continued"
        " and keep_final runs to results/campaign/<run>/final/ (to commit), and exit",
    )
    p.add_argument("--runs-dir", type=Path, default=REPO / "runs")
    p.add_argument("--results-dir", type=Path, default=REPO / "results" / "campaign")
    p.add_argument("--tables-dir", type=Path, default=REPO / "docs" / "results")
    p.add_argument(
        "--parked-dir", type=Path, default=None, help="default: in_progress/ beside --results-dir"
    )
    p.add_argument(
        "--ray",
        action="store_true",
        help="run each run as a Ray Tune trial: a local Ray runtime, one trial at a time",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --ray: an existing Ray cluster (HOST:PORT or auto), concurrent trials",
    )
    a = p.parse_args(argv)
    old_handler = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        campaign = Campaign(
            load_campaign(a.config), a.runs_dir, a.results_dir, a.tables_dir, a.parked_dir
        )
        if a.list:
            for exp, spec, state in campaign.plan(a.only):
                source = "" if state == "done" else campaign.source(spec)
                if state == "wait":
                    source = f"for {spec.base.name}"  # type: ignore[union-attr]
                print(f"{exp.name:>14}  {spec.name:<40} {state}{f' ({source})' if source else ''}")
            return 0
        if a.park:
            for path in campaign.park_stopped(a.only):
                print(f"[campaign] parked {path}")
            return 0
        if not a.tables and (a.ray or a.address):
            from training.ray_campaign import run_on_ray

            run_on_ray(campaign, a.config, a.only, a.max_runs, a.stop_after_minutes, a.address)
        elif not a.tables:
            campaign.run(a.only, a.max_runs, a.stop_after_minutes)
        for path in campaign.tables():
            print(f"[campaign] wrote {path}")
    except KeyboardInterrupt:
        print("[campaign] interrupted; the run in progress saved a checkpoint", file=sys.stderr)
        return 130
    except ConfigError as exc:  # the user's campaign file or flags: as argparse, status 2
        print(f"[campaign] error: {one_line(exc)}", file=sys.stderr)
        return 2
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"[campaign] error: {one_line(exc)}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, old_handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
