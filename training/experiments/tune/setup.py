"""The GRU search's setup: training/configs/tune.yaml validated, and what one trial trains."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from training import CONFIG_DIR
from training.rl.ray_runtime import parse_resources
from training.rl.train_config import ACTUATORS, build_config, deep_merge, model_architecture
from training.task.conditions import FRICTIONS

DEFAULT_CONFIG = CONFIG_DIR / "tune.yaml"
METRIC = "return_avg"  # training return (thesis scale), mean of the last RETURN_WINDOW iterations
RETURN_WINDOW = 10
PARAMS = ("gru_layers", "gru_hidden_size", "seq_len", "learning_rate")
TOP_KEYS = {"name", "algo", "train", "configurations", "seeds", "steps", "max_minutes",
            "sampler_seed", "asha", "resources_per_trial", "config", "search"}  # fmt: skip


@dataclass(frozen=True)
class TuneSetup:
    """tune.yaml, validated: every key known, every range non-empty."""

    name: str
    algo: str
    train: str
    configurations: int
    seeds: int
    steps: int
    max_minutes: float
    sampler_seed: int
    grace_iterations: int
    reduction_factor: int
    resources: dict[str, float]
    config: dict[str, Any]
    layers: tuple[int, ...]
    hidden: tuple[int, int, int]  # low, high, step
    seq_lens: tuple[int, ...]
    lr: tuple[float, float, bool]  # low, high, log
    note: str = ""  # printed under the table's title (e.g. "a smoke run, not a result")
    actuator: str = "learned"  # train.py --actuator (its default since v2)


def load_setup(path: Path = DEFAULT_CONFIG) -> TuneSetup:
    """Read and check tune.yaml; ValueError with a one-line reason for a bad search space."""
    d = yaml.safe_load(Path(path).read_text()) or {}
    optional = {"note", "actuator"}
    if set(d) - TOP_KEYS - optional or TOP_KEYS - set(d):
        raise ValueError(f"{path}: unknown keys {sorted(set(d) - TOP_KEYS - optional)}, "
                         f"missing {sorted(TOP_KEYS - set(d))}")  # fmt: skip
    s = d["search"] or {}
    if set(s) != set(PARAMS):
        raise ValueError(f"{path}: search must set exactly {list(PARAMS)}, got {sorted(s)}")
    if d["algo"] not in ("ppo-rnn-concat", "ppo-rnn-hidden"):
        raise ValueError(f"{path}: algo must be a GRU one (ppo-rnn-concat/-hidden): {d['algo']}")
    if d.get("actuator", "learned") not in ACTUATORS:
        raise ValueError(f"{path}: actuator {d['actuator']!r} not in {list(ACTUATORS)}")
    if str(d["train"]) not in FRICTIONS:
        raise ValueError(f"{path}: train {d['train']!r} not in {FRICTIONS}")
    layers, seqs = tuple(s["gru_layers"] or ()), tuple(s["seq_len"] or ())
    if not layers or any(not isinstance(x, int) or x < 1 for x in layers):
        raise ValueError(f"{path}: search.gru_layers must be a list of ints >= 1: {layers}")
    if not seqs or any(not isinstance(x, int) or x < 1 for x in seqs):
        raise ValueError(f"{path}: search.seq_len must be a list of ints >= 1: {seqs}")
    h, lr = s["gru_hidden_size"], s["learning_rate"]
    if not isinstance(h, dict) or set(h) - {"low", "high", "step"}:
        raise ValueError(f"{path}: search.gru_hidden_size must be {{low, high, step}}: {h}")
    hidden = (int(h["low"]), int(h["high"]), int(h.get("step", 1)))
    if not 1 <= hidden[0] <= hidden[1] or hidden[2] < 1 or (hidden[1] - hidden[0]) % hidden[2]:
        raise ValueError(f"{path}: search.gru_hidden_size needs 1 <= low <= high, (high - low) "
                         f"a multiple of step: {h}")  # fmt: skip
    if not isinstance(lr, dict) or set(lr) - {"low", "high", "log"}:
        raise ValueError(f"{path}: search.learning_rate must be {{low, high, log}}: {lr}")
    lrs = (float(lr["low"]), float(lr["high"]), bool(lr.get("log", True)))
    if not 0 < lrs[0] < lrs[1]:
        raise ValueError(f"{path}: search.learning_rate needs 0 < low < high: {lr}")
    asha = d["asha"] or {}
    if set(asha) != {"grace_iterations", "reduction_factor"}:
        raise ValueError(f"{path}: asha needs exactly grace_iterations, reduction_factor: {asha}")
    ints = {k: int(d[k]) for k in ("configurations", "seeds", "steps")}
    if min(ints.values()) < 1 or int(asha["reduction_factor"]) < 2:
        raise ValueError(f"{path}: configurations, seeds, steps >= 1, reduction_factor >= 2")
    return TuneSetup(
        str(d["name"]), d["algo"], str(d["train"]), ints["configurations"], ints["seeds"],
        ints["steps"], float(d["max_minutes"]), int(d["sampler_seed"]),
        int(asha["grace_iterations"]), int(asha["reduction_factor"]),
        parse_resources(d["resources_per_trial"] or {}, str(path)), d["config"] or {},
        layers, hidden, seqs, lrs, str(d.get("note", "")), str(d.get("actuator", "learned")),
    )  # fmt: skip


def base_runner(setup: TuneSetup) -> Any:
    """The search's runner config before a trial sets its sequence length.

    The base rollout need not be a multiple of the default seq_len (128): each trial's rollout
    becomes lcm(rollout, seq_len), so the base is validated with seq_len = the rollout itself.
    """
    rollout = (setup.config.get("runner") or {}).get("num_steps_per_env")
    pin = {"model": {"seq_len": rollout}} if rollout else {}
    return build_config(
        model_architecture(setup.algo), overrides=deep_merge(setup.config, pin)
    ).runner


def grace_samples(setup: TuneSetup) -> int:
    """ASHA's first rung in samples: every trial trains at least this much, so all compare here."""
    base = base_runner(setup)
    return min(setup.steps, setup.grace_iterations * base.num_envs * base.num_steps_per_env)


def trial_overrides(setup: TuneSetup, params: dict[str, Any], seed: int) -> dict[str, Any]:
    """train.py --config for one trial; rollouts as long as the sequence (a multiple of it)."""
    base = base_runner(setup).num_steps_per_env
    return deep_merge(setup.config, {
        "model": {k: int(params[k]) for k in ("gru_layers", "gru_hidden_size", "seq_len")},
        "ppo": {"learning_rate": float(params["learning_rate"])},
        "runner": {"num_steps_per_env": math.lcm(base, int(params["seq_len"])), "seed": seed},
    })  # fmt: skip


def trial_name(params: dict[str, Any], seed: int) -> str:
    """The thesis's label (2c-16h-256s), the learning rate and the seed: one dir per trial."""
    return f"{config_label(params)}_lr{float(params['learning_rate']):.2e}_s{seed}"


def config_label(params: dict[str, Any]) -> str:
    return f"{params['gru_layers']}c-{params['gru_hidden_size']}h-{params['seq_len']}s"
