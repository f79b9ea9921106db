"""Evaluate trained runs on the six test conditions and write the thesis-style tables.

For every run directory (one seed of one algorithm) and every test condition (FI 0.0, 0.1, 0.5,
1.0, RR, RI; or, with --conditions, the rough terrains of Table 4.8) this runs K robots for a
fixed number of episodes with fixed evaluation seeds, deterministic (mean) actions, and the GRU
state zeroed once at the start of the trial and then carried across episodes (RL², if the run
was trained that way). Returns are on the thesis scale.

Tables (Markdown + CSV, training/evaluation/tables.py): one block per training condition, rows =
test conditions, mean ± 95 % CI over seeds, best in bold, '*' = not significantly different from
the best. Every per-episode value is written to per_episode.json, so `--from-json` rebuilds the
tables without simulating again.

    python training/evaluate.py runs/ppo_rr_s* runs/ppo_rnn_concat_rr_s* --out results/ --plot
    python training/evaluate.py runs/*_mixed_s* --conditions mixed boxes pyramid_slope \
        pyramid_slope_inv random_rough --out results/rough

`--height-scan flat` evaluates PPO-Sensor runs with every scan point reading the ground height
under the base (algo "ppo-sensor-flat-scan"): whatever return that costs is what the policy gets
from seeing the terrain's shape.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch

from training.evaluation.grounds import CONDITIONS, condition_arg, condition_env_config
from training.evaluation.plots import plot_learning_curves
from training.evaluation.rollout import (
    EVAL_SEED,
    RUNS_HELP,
    SCAN_MODES,
    checkpoint_of,
    evaluate_runs,
)
from training.evaluation.tables import results_from_json, table_legend, write_tables
from training.rl.config import positive_int, run_cli
from training.task.conditions import FRICTIONS

__all__ = ["checkpoint_of", "condition_env_config", "main"]  # anymal_bringup.eval_video


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("runs", nargs="*", type=Path, help=RUNS_HELP)
    p.add_argument("--conditions", nargs="+", default=list(FRICTIONS), type=condition_arg,
                   help=f"{' | '.join(CONDITIONS)} | mu<value> (a constant μ)")  # fmt: skip
    p.add_argument("--envs", type=positive_int, default=32, help="robots per condition (K)")
    p.add_argument("--episodes-per-env", type=positive_int, default=1)
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="evaluation seed (fixed)")
    p.add_argument("--out", type=Path, default=Path("results"))
    p.add_argument("--plot", action="store_true", help="learning curves (PNG) from progress.csv")
    p.add_argument("--height-scan", choices=SCAN_MODES, default="terrain",
                   help="PPO-Sensor only: 'flat' feeds the scan of flat ground at the height\n"
                        "under the base (does the policy use the terrain's shape?)")  # fmt: skip
    p.add_argument("--from-json", nargs="+", type=Path, default=[],
                   help="rebuild tables from per_episode.json, no simulation")  # fmt: skip
    p.add_argument("--video", type=int, default=0, metavar="N",
                   help="also render N robots per run and condition to <out>/videos/")  # fmt: skip
    a = p.parse_args(argv)
    if not a.runs and not a.from_json:
        p.error("give run directories or --from-json files")
    torch.set_num_threads(1)
    results = []
    for f in a.from_json:
        results += results_from_json(json.loads(f.read_text()))
    results += evaluate_runs(
        a.runs, a.conditions, a.envs, a.episodes_per_env, a.seed, scan=a.height_scan
    )
    text = write_tables(results, a.out, table_legend(a.envs, a.episodes_per_env, a.seed))
    print(text)
    if a.video:  # rendering lives in anymal_bringup.eval_video
        from anymal_bringup.eval_video import render_eval_videos

        render_eval_videos(a.runs, a.conditions, a.video, a.out, a.seed)
    if a.plot:
        dirs = [r for r in a.runs if r.is_dir() and (r / "progress.csv").exists()]
        if dirs:
            plot_learning_curves(dirs, a.out / "learning_curves.png")
            plot_learning_curves(dirs, a.out / "learning_curves_wall.png", x_key="wall_s")
            plot_learning_curves(dirs, a.out / "tracking_error.png", "lin_vel_error_m_s")
    return results


if __name__ == "__main__":
    run_cli(main, "evaluate.py")
