"""The campaign's plan: training/configs/campaign.yaml read into experiments and their runs."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from training import CONFIG_DIR, REPO
from training.evaluation.grounds import CONDITIONS
from training.evaluation.tables import ALGO_LABEL
from training.rl.config import ConfigError, check_range, one_line
from training.rl.train_config import ACTUATORS
from training.task.conditions import FRICTIONS, TERRAINS

DEFAULT_CONFIG = CONFIG_DIR / "campaign.yaml"


RESET_SUFFIX = "-reset"  # algorithm name suffix: GRU state reset at every episode (no RL²)


@dataclass(frozen=True)
class RunSpec:
    """One training run: an algorithm, a training condition and a seed, with its budget."""

    algo: str  # as algo_name names it: ppo, ppo-rnn-concat, ppo-sensor, ...-reset
    train: str  # friction condition
    terrain: str  # "flat" or a rough terrain
    seed: int
    steps: int
    max_minutes: float
    config: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    tag: str = ""  # run-name part of an experiment that trains a condition again (e.g. "long")
    # The finished run of a shorter experiment that this one goes on from (`continues:`).
    base: RunSpec | None = field(default=None, compare=False, hash=False)
    # What the policy trains with; the v1 experiments used the ideal PD (train_config.ACTUATORS).
    actuator: str = "ideal_pd"
    # The finished run whose final model this one starts from with its own config (`fine_tunes:`).
    init: RunSpec | None = field(default=None, compare=False, hash=False)

    @property
    def waits_for(self) -> RunSpec | None:
        """The run that must finish before this one can start (continued or fine-tuned)."""
        return self.base or self.init

    @property
    def name(self) -> str:
        friction = self.train.lower() if self.train in ("RR", "RI") else f"fi{self.train}"
        ground = "" if self.terrain == "flat" else f"_{self.terrain}"
        tag = f"_{self.tag}" if self.tag else ""
        return f"{self.algo.replace('-', '_')}_{friction}{ground}{tag}_s{self.seed}"

    @property
    def train_label(self) -> str:
        """train_label of the finished run."""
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
        "fine_tunes",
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
        bad = [t for t in test if t not in CONDITIONS]
        if bad:
            raise ConfigError(f"{path}: {e['name']}: unknown test conditions {bad}")
        for algo in e["algos"]:
            if algo.removesuffix(RESET_SUFFIX) not in ALGO_LABEL:
                raise ConfigError(f"{path}: {e['name']}: unknown algorithm {algo!r}")
        actuator = str(e.get("actuator", "ideal_pd"))
        if actuator not in ACTUATORS:
            raise ConfigError(f"{path}: {e['name']}: actuator {actuator!r} not in {ACTUATORS}")
        if "continues" in e and "fine_tunes" in e:
            raise ConfigError(f"{path}: {e['name']}: continues and fine_tunes exclude each other")
        bases = _bases(path, e, experiments, train, terrain)
        inits = _inits(path, e, experiments)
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
                inits.get((algo, int(seed))),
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


def _earlier(path: Path, e: dict, key: str, earlier: list[Experiment]) -> Experiment:
    """The earlier experiment that `e` names under `key` (continues / fine_tunes); its runs
    need a run_tag to be named apart from that experiment's.
    """
    base = next((x for x in earlier if x.name == e[key]), None)
    if base is None:
        raise ConfigError(f"{path}: {e['name']}: {key} {e[key]!r}: no earlier experiment")
    if not e.get("run_tag"):
        raise ConfigError(f"{path}: {e['name']}: needs a run_tag to tell its runs apart")
    return base


def _inits(path: Path, e: dict, earlier: list[Experiment]) -> dict[tuple[str, int], RunSpec]:
    """(algo, seed) -> the run whose final model `e`'s run of that algo and seed fine-tunes."""
    if "fine_tunes" not in e:
        return {}
    base = _earlier(path, e, "fine_tunes", earlier)
    runs = {(s.algo, s.seed): s for s in base.runs}
    missing = [(a, int(s)) for s in e["seeds"] for a in e["algos"] if (a, int(s)) not in runs]
    if missing:
        raise ConfigError(f"{path}: {e['name']}: {base.name} has no run of (algo, seed) {missing}")
    return runs


def _bases(
    path: Path, e: dict, earlier: list[Experiment], train: str, terrain: str
) -> dict[tuple[str, int], RunSpec]:
    """(algo, seed) -> the run of the experiment that `e` continues; {} if it continues none."""
    if "continues" not in e:
        return {}
    name = e["name"]
    base = _earlier(path, e, "continues", earlier)
    first = base.runs[0]
    if (first.train, first.terrain) != (train, terrain):
        raise ConfigError(f"{path}: {name}: must train on what {base.name} trains on")
    if int(e["steps"]) <= first.steps:
        raise ConfigError(f"{path}: {name}: steps must exceed {base.name}'s {first.steps}")
    if (e.get("config") or {}) != first.config:
        raise ConfigError(f"{path}: {name}: config must equal {base.name}'s, which it resumes")
    return {(s.algo, s.seed): s for s in base.runs}
