"""GRU hyper-parameter search on Ray Tune: Optuna picks, ASHA stops early, seeds repeat (issue 41).

The search of thesis §3.6 (Tables 3.3-3.5): GRU layers, hidden size, sequence length and the
learning rate, on RR with the project's own train.py. Each trial is one (configuration, seed):
a train.py process in runs/tune/<name>/<trial>/ whose progress.csv rows are reported to Tune as
they are written, so ASHA can stop a trial that trails at 30, 90, 270 ... iterations' worth of
samples. Optuna sees the mean over a configuration's seeds (Tune's Repeater).

    python training/tune.py                              # training/configs/tune.yaml, local Ray
    python training/tune.py --address auto               # on a running cluster
    python training/tune.py --tables                     # table and plot from finished trials

Resuming is the campaign's mechanism, not Tune's experiment restore: the sampler is seeded, so
a new invocation proposes the same configurations in the same order, and a trial whose directory
holds a checkpoint replays its logged rows (seconds) and trains on only if its budget is not
spent. A kill -9 of the driver takes the trials down with it (their train.py saves on SIGTERM),
and the next invocation repeats none of the finished trials.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training.campaign import _trim_curve
from training.ray_campaign import (
    RayUnavailableError,
    check_address,
    die_with_parent,
    parse_resources,
    ray_runtime,
    require_ray,
    tune_run_config,
)
from training.train import ACTUATORS, FRICTIONS, build_config, deep_merge, model_algo

REPO = Path(__file__).resolve().parent.parent
DEFAULT_CONFIG = REPO / "training" / "configs" / "tune.yaml"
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
    return build_config(model_algo(setup.algo), overrides=deep_merge(setup.config, pin)).runner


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


# ---------------------------------------------------------------------------- one trial
def _rows(run_dir: Path) -> list[dict[str, str]]:
    path = run_dir / "progress.csv"
    return list(csv.DictReader(path.open())) if path.exists() else []


class _Reporter:
    """progress.csv rows -> tune.report, one per training iteration, with the smoothed return."""

    def __init__(self) -> None:
        from ray import tune

        self._report, self.sent, self._returns = tune.report, 0, []

    def send(self, rows: list[dict[str, str]]) -> None:
        for row in rows[self.sent :]:
            self.sent += 1
            if row["episode_return"]:
                self._returns.append(float(row["episode_return"]))
            if not self._returns:
                continue  # no episode has ended yet: nothing to compare
            self._report({
                METRIC: float(np.mean(self._returns[-RETURN_WINDOW:])),
                "iteration": int(row["iteration"]),
                "env_steps": int(row["env_steps"]),
            })  # fmt: skip


def tune_trial(config: dict[str, Any], setup: TuneSetup, runs_dir: Path) -> None:
    """Train (resume, or only replay) one (configuration, seed) and report every iteration."""
    from rl2_controller.checkpoint import load_checkpoint

    params = {k: config[k] for k in PARAMS}
    seed = int(config.get("__trial_index__", 0))  # Repeater: 0 .. seeds-1 within a group
    run_dir = runs_dir / trial_name(params, seed)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "params.json").write_text(json.dumps({**params, "seed": seed}) + "\n")
    reporter = _Reporter()
    ckpt = run_dir / "checkpoints" / "last.pt"
    if ckpt.exists():
        c = load_checkpoint(ckpt)["counters"]
        _trim_curve(run_dir / "progress.csv", c["iteration"])  # rows after the last save
        reporter.send(_rows(run_dir))
        if c["env_steps"] >= setup.steps or c["wall_s"] / 60.0 >= setup.max_minutes:
            return  # finished before: replayed, not repeated
        cmd = ["--resume", str(run_dir)]
    else:
        overrides = run_dir / "overrides.yaml"
        overrides.write_text(yaml.safe_dump(trial_overrides(setup, params, seed)))
        cmd = ["--algo", setup.algo, "--friction", setup.train, "--seed", str(seed),
               "--config", str(overrides), "--out", str(run_dir),
               "--actuator", setup.actuator]  # fmt: skip
    cmd = [sys.executable, str(REPO / "training" / "train.py"), *cmd, "--steps", str(setup.steps),
           "--max-minutes", str(setup.max_minutes), "--no-progress"]  # fmt: skip
    with (run_dir / "train.log").open("a") as log:
        log.write(f"$ {' '.join(cmd)}\n")
        log.flush()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=REPO,
                                preexec_fn=die_with_parent)  # fmt: skip
        while proc.poll() is None:
            reporter.send(_rows(run_dir)[:-1])  # the last row may be half written
            time.sleep(0.5)
    reporter.send(_rows(run_dir))
    if proc.returncode != 0:
        raise RuntimeError(f"train.py exited {proc.returncode}; see {run_dir / 'train.log'}")


# ---------------------------------------------------------------------------- the search
def search(setup: TuneSetup, runs_dir: Path, address: str | None) -> None:
    """Run the whole search (what is already finished replays in seconds)."""
    require_ray()
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search import Repeater
    from ray.tune.search.optuna import OptunaSearch

    if address:
        check_address(address)  # in one line, before anything is built
    lo, hi, step = setup.hidden
    lr_lo, lr_hi, log = setup.lr
    space = {
        "gru_layers": tune.choice(list(setup.layers)),
        "gru_hidden_size": tune.qrandint(lo, hi, step) if step > 1 else tune.randint(lo, hi + 1),
        "seq_len": tune.choice(list(setup.seq_lens)),
        "learning_rate": tune.loguniform(lr_lo, lr_hi) if log else tune.uniform(lr_lo, lr_hi),
    }
    # ASHA's clock is samples, not iterations: a 256-step sequence makes iterations twice as long.
    base = base_runner(setup)
    grace = min(setup.steps, setup.grace_iterations * base.num_envs * base.num_steps_per_env)
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=setup.sampler_seed)
    searcher = Repeater(OptunaSearch(sampler=sampler), repeat=setup.seeds)
    scheduler = ASHAScheduler(time_attr="env_steps", max_t=setup.steps, grace_period=grace,
                              reduction_factor=setup.reduction_factor)  # fmt: skip
    runs_dir.mkdir(parents=True, exist_ok=True)
    with ray_runtime(address) as local:
        trainable = tune.with_parameters(tune_trial, setup=setup, runs_dir=runs_dir.resolve())
        resources = {"CPU": 1.0} if local else setup.resources
        tuner = tune.Tuner(
            tune.with_resources(trainable, resources),
            param_space=space,
            tune_config=tune.TuneConfig(
                metric=METRIC,
                mode="max",
                search_alg=searcher,
                scheduler=scheduler,
                num_samples=setup.configurations * setup.seeds,
                max_concurrent_trials=1 if local else None,
                reuse_actors=False,
            ),  # fmt: skip
            run_config=tune_run_config(runs_dir / "ray", time.strftime("tune-%Y%m%d-%H%M%S")),
        )
        results = tuner.fit()
    errors = [r for r in results if r.error is not None]
    if errors:
        last = str(errors[0].error).strip().splitlines()[-1]
        raise RuntimeError(f"{len(errors)} trial(s) failed, first: {last} ({errors[0].path})")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    p.add_argument("--address", default=None, help="Ray cluster: HOST:PORT or auto")
    p.add_argument("--tables", action="store_true", help="only the table and plot")
    p.add_argument("--runs-dir", type=Path, default=REPO / "runs" / "tune")
    p.add_argument("--results-dir", type=Path, default=REPO / "results" / "tune")
    p.add_argument("--docs-dir", type=Path, default=REPO / "docs" / "results" / "tune")
    a = p.parse_args(argv)
    from training import tune_report

    try:
        setup = load_setup(a.config)
        runs = a.runs_dir / setup.name
        if not a.tables:
            search(setup, runs, a.address)
        for path in tune_report.write(setup, runs, a.results_dir / setup.name,
                                      a.docs_dir / setup.name):  # fmt: skip
            print(f"[tune] wrote {path}")
    except KeyboardInterrupt:
        print("[tune] interrupted; the trials in progress saved checkpoints", file=sys.stderr)
        return 130
    except (RayUnavailableError, RuntimeError, ValueError, OSError, KeyError) as exc:
        print(f"[tune] error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
