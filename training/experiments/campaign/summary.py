"""A finished run's committed summary: its evaluation episodes, learning curve and metadata.

results/campaign/<run>/ holds per_episode.json (every evaluation episode, from which the tables
are rebuilt), curve.csv (the learning curve) and summary.json (config, steps, wall-clock, the mean
of each metric per condition).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import torch

from rl2_controller.checkpoint import code_version, load_checkpoint
from training.evaluation.rollout import checkpoint_of, evaluate_runs
from training.evaluation.tables import METRICS, results_to_json
from training.experiments.campaign.plan import RunSpec

CURVE_COLUMNS = ("iteration", "env_steps", "wall_s", "steps_per_s", "episode_return",
                 "lin_vel_error_m_s", "fall_rate")  # fmt: skip


def write_summary(
    spec: RunSpec,
    run_dir: Path,
    out: Path,
    test: tuple[str, ...],
    eval_envs: int,
    kept_episodes: list[dict],
) -> None:
    """Evaluate `run_dir`'s checkpoint on the conditions of `test` that `kept_episodes` lacks and
    write the run's summary to `out` (the kept episodes and the new ones).
    """
    data = load_checkpoint(checkpoint_of(run_dir))
    out.mkdir(parents=True, exist_ok=True)
    missing = [t for t in test if t not in {r["test"] for r in kept_episodes}]
    print(f"[campaign] evaluate {spec.name} on {missing}", flush=True)
    torch.set_num_threads(1)
    new = evaluate_runs([run_dir], missing, eval_envs, log=False)
    for r in new:
        r["run"] = spec.name
    episodes = kept_episodes + results_to_json(new)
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
            r["test"]: {m: round(float(np.mean(r[m])), 4) for m in METRICS} for r in episodes
        },
        "train_config": data["train_config"],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
