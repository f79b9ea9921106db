"""Sim-to-sim "hardware mode" check: the same policy with its training actuator vs the SEA.

A policy trained with the learned actuator net is evaluated twice on the same conditions, robots
and evaluation seeds: once with the learned net (what it was trained with) and once with the
ground-truth series-elastic drive model (actuator_net.sea, the stand-in for the real ANYdrive).
The return lost in hardware mode is the sim-to-sim gap the actuator net is meant to close
(target: <= 10 %). Running it on an ideal-PD policy shows the gap without the net.

    python training/experiments/hardware_gap.py runs/ppo_rnn_concat_rr_learned_s0 \
        --out docs/hardware_gap.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import torch

from training.evaluation.policy_source import load_policy
from training.evaluation.rollout import EVAL_SEED, evaluate_run
from training.rl.config import positive_int, run_cli
from training.task.conditions import FRICTIONS

HARDWARE = "sea"


def hardware_gap(
    checkpoint: Path, conditions: list[str], num_envs: int, seed: int = EVAL_SEED
) -> dict[str, Any]:
    """Per condition: return, tracking error and falls with the training actuator and the SEA.

    `checkpoint`: a run directory, checkpoint, shipped policy directory or exported .pt.
    """
    source = load_policy(checkpoint)
    trained_with = source.actuator
    rows = {}
    for i, cond in enumerate(conditions):
        row = {}
        for drive in (trained_with, HARDWARE):
            r = evaluate_run(source, cond, num_envs, 1, seed + i, actuator=drive)
            row[drive] = {k: round(float(v.mean()), 4) for k, v in r.items()}
        sim, hw = row[trained_with]["return"], row[HARDWARE]["return"]
        row["return_loss_pct"] = round(100.0 * (sim - hw) / abs(sim), 2) if sim else None
        rows[cond] = row
    sims = [rows[c][trained_with]["return"] for c in conditions]
    hws = [rows[c][HARDWARE]["return"] for c in conditions]
    mean_sim, mean_hw = sum(sims) / len(sims), sum(hws) / len(hws)
    return {
        "checkpoint": str(checkpoint),
        "trained_with": trained_with,
        "hardware": HARDWARE,
        "robots_per_condition": num_envs,
        "evaluation_seed": seed,
        "conditions": rows,
        "mean_return": {trained_with: round(mean_sim, 4), HARDWARE: round(mean_hw, 4)},
        "mean_return_loss_pct": round(100.0 * (mean_sim - mean_hw) / abs(mean_sim), 2),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "run", type=Path, help="run directory, checkpoint, policy directory or exported policy.pt"
    )
    p.add_argument("--conditions", nargs="+", default=list(FRICTIONS), choices=FRICTIONS)
    p.add_argument("--envs", type=positive_int, default=32)
    p.add_argument("--seed", type=int, default=EVAL_SEED)
    p.add_argument("--out", type=Path, default=None, help="write the JSON here too")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    result = hardware_gap(a.run, a.conditions, a.envs, a.seed)
    sim, hw = result["trained_with"], result["hardware"]
    print(f"{'FI':>4} | return {sim:>9} | return {hw:>4} | loss | err {sim} | err {hw}")
    for cond, row in result["conditions"].items():
        print(f"{cond:>4} | {row[sim]['return']:16.2f} | {row[hw]['return']:11.2f} | "
              f"{row['return_loss_pct']:+5.1f} % | {row[sim]['lin_vel_error_m_s']:.3f} | "
              f"{row[hw]['lin_vel_error_m_s']:.3f}")  # fmt: skip
    print(f"mean return loss in hardware mode: {result['mean_return_loss_pct']:+.1f} %")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(result, indent=1) + "\n")
    print(
        json.dumps(
            {"mean_return_loss_pct": result["mean_return_loss_pct"], **result["mean_return"]}
        )
    )
    return result


if __name__ == "__main__":
    run_cli(main, "hardware_gap.py")
