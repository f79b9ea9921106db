"""GRU hyper-parameter search on Ray Tune: Optuna picks, ASHA stops early, seeds repeat.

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
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training import REPO
from training.experiments.tune.setup import (
    DEFAULT_CONFIG,
    METRIC,
    PARAMS,
    RETURN_WINDOW,
    TuneSetup,
    grace_samples,
    load_setup,
    trial_name,
    trial_overrides,
)
from training.rl.logger import truncate_progress
from training.rl.ray_runtime import (
    RayUnavailableError,
    check_address,
    die_with_parent,
    ray_runtime,
    require_ray,
    tune_run_config,
)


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
        truncate_progress(run_dir / "progress.csv", c["iteration"])  # rows after the last save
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
    grace = grace_samples(setup)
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
    from training.experiments.tune import report as tune_report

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
