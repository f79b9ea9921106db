"""Return against the ground's friction coefficient: at which μ does each policy start walking?

Why: our RR-trained policies fall on FI 0.0 and walk on FI 0.1, so the thesis's FI 0.1 row,
where its PPO scores 6.3 and its PPO-RNN-Concat 16.1, sits on a cliff that our six test
conditions step over. If the thesis's FI values were the terrain's coefficients combined by
"multiply" with ANYmal C's 0.8 static / 0.6 dynamic body material (IsaacLab's standard task;
docs/DECISIONS.md, "Friction"), its contacts saw μ = 0.06, 0.3 and 0.6 where ours see 0.1, 0.5
and 1.0. This sweep evaluates trained runs on constant-μ grounds ("mu<value>" conditions of
evaluate.py: static = dynamic = μ, the GRU state carried across episodes as in every evaluation)
and writes, per algorithm, the return (mean ± 95 % CI over seeds) at each μ, a plot, and per run
the μ at which the return first reaches half of its best value on the grid.

Every μ uses the same evaluation seed, so the commands, pushes and reset states are the same
at every μ (a paired comparison along the grid). Results are cached per (run, μ) in
`per_episode.json`: an interrupted sweep resumes, and `--tables` rebuilds the outputs alone.

    python training/friction_sweep.py runs/ppo_rr_s? runs/ppo_rnn_*_rr_s?  # -> --out
    python training/friction_sweep.py --tables
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from terrain_manager.friction import FIXED_CONDITIONS
from training.evaluation.grounds import constant_mu, mu_condition
from training.evaluation.policy_source import load_policy
from training.evaluation.rollout import EVAL_SEED, evaluate_run
from training.evaluation.stats import ci95
from training.evaluation.study import add_study_args, run_or_load_study
from training.evaluation.tables import (
    ALGO_LABEL,
    ALGO_ORDER,
    THESIS_TABLES,
    algo_name,
    build_tables,
    results_from_json,
    results_to_json,
    table_legend,
    train_label,
)
from training.rl.config import run_cli

DEFAULT_MU_GRID = (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.3, 0.6, 1.0)
THESIS_TABLE_OF_TRAIN = {"0.1": "4.3", "RR": "4.6", "RI": "4.7"}
# The thesis's FI 0.1 / 0.5 / 1.0 if its contacts multiplied them by the robot's 0.8 / 0.6
# (MuJoCo's single coefficient = the smaller product, 0.6 * FI).
MULTIPLY_READING_MU = {"0.1": 0.06, "0.5": 0.3, "1.0": 0.6}


def sweep(
    runs: list[Path],
    mus: list[float],
    num_envs: int,
    cache: Path,
    seed: int = EVAL_SEED,
) -> list[dict[str, Any]]:
    """Evaluate every run on every μ, skipping (run, μ) pairs already in `cache`."""
    results = results_from_json(json.loads(cache.read_text())) if cache.exists() else []
    sizes = {r["return"].size for r in results}
    if sizes - {num_envs}:
        raise ValueError(f"{cache} holds sweeps with {sorted(sizes)} robots, not {num_envs}: "
                         "use the same --envs or another --out")  # fmt: skip
    done = {(r["run"], r["test"]) for r in results}
    for run in runs:
        source = load_policy(run)
        algo, train = algo_name(source.info), train_label(source.info)
        for mu in mus:
            test = mu_condition(mu)
            if (str(run), test) in done:
                continue
            r = evaluate_run(source, test, num_envs, 1, seed)
            results.append({"run": str(run), "algo": algo, "train": train, "test": test, **r})
            ret, fell = r["return"].mean(), r["fell"].mean()
            print(f"{run} μ {mu:<5g} return {ret:6.2f}  falls {fell:.2f}", flush=True)
            cache.parent.mkdir(parents=True, exist_ok=True)
            cache.write_text(json.dumps(results_to_json(results)))  # after every pair: resumable
    return results


def half_return_mu(mus: np.ndarray, returns: np.ndarray) -> float | None:
    """Smallest μ (linear interpolation) where the return reaches half its best on the grid.

    The best, not the value at the largest μ: our policies score less at μ = 1 than at 0.3.
    """
    order = np.argsort(mus)
    mus, returns = mus[order], returns[order]
    target = 0.5 * returns.max()
    if target <= 0:
        return None
    above = np.nonzero(returns >= target)[0]
    i = int(above[0])
    if i == 0:
        return float(mus[0])
    m0, m1, r0, r1 = mus[i - 1], mus[i], returns[i - 1], returns[i]
    return float(m0 + (target - r0) / (r1 - r0) * (m1 - m0))


def per_run_table(results: list[dict[str, Any]]) -> str:
    """Markdown: per run, the return at each μ and the half-return μ."""
    by_run: dict[str, dict[float, float]] = defaultdict(dict)
    algo_of = {}
    for r in results:
        by_run[r["run"]][constant_mu(r["test"])] = float(r["return"].mean())
        algo_of[r["run"]] = r["algo"]
    mus = sorted({m for d in by_run.values() for m in d})
    lines = ["| run | " + " | ".join(f"μ {m:g}" for m in mus) + " | μ at half return |",
             "|---|" + "---|" * (len(mus) + 1)]  # fmt: skip
    order = {a: i for i, a in enumerate(ALGO_ORDER)}
    for run in sorted(by_run, key=lambda k: (order.get(algo_of[k], 99), k)):
        d = by_run[run]
        cells = [f"{d[m]:.2f}" if m in d else "–" for m in mus]
        complete = all(m in d for m in mus)
        half = half_return_mu(np.array(mus), np.array([d[m] for m in mus])) if complete else None
        lines.append(f"| {Path(run).name} | " + " | ".join(cells)
                     + f" | {'–' if half is None else f'{half:.3f}'} |")  # fmt: skip
    return "\n".join(lines)


def thesis_points(train: str) -> dict[str, dict[float, float]]:
    """The thesis's mean returns at its FI test grounds for runs trained on `train`, by algo."""
    table = THESIS_TABLE_OF_TRAIN.get(train)
    if table is None:
        return {}
    data = yaml.safe_load(THESIS_TABLES.read_text())[table]
    return {algo: {float(c): v[0] for c, v in row.items() if c in FIXED_CONDITIONS}
            for algo, row in data.items()}  # fmt: skip


def plot_sweep(results: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_algo: dict[str, dict[str, dict[float, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in results:
        by_algo[r["algo"]][r["run"]][constant_mu(r["test"])] = float(r["return"].mean())
    trains = {r["train"] for r in results}
    thesis = thesis_points(trains.pop()) if len(trains) == 1 else {}
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, algo in enumerate(a for a in ALGO_ORDER if a in by_algo):
        color = f"C{k}"
        if algo in thesis:
            mus, means = zip(*sorted(thesis[algo].items()))
            ax.plot(mus, means, ls="none", marker="x", ms=7, mew=2, color=color)
        runs = by_algo[algo]
        mus = sorted(set.intersection(*(set(d) for d in runs.values())))
        curves = np.array([[runs[run][m] for m in mus] for run in sorted(runs)])
        for c in curves:
            ax.plot(mus, c, color=color, lw=0.8, alpha=0.35)
        mean = curves.mean(axis=0)
        label = f"{ALGO_LABEL.get(algo, algo)} ({len(curves)} seeds)"
        ax.plot(mus, mean, color=color, lw=2.2, marker="o", ms=3, label=label)
        if len(curves) >= 3:
            half = np.array([ci95(curves[:, j])[1] for j in range(len(mus))])
            ax.fill_between(mus, mean - half, mean + half, color=color, alpha=0.15)
    for fi, mu in MULTIPLY_READING_MU.items():
        ax.axvline(mu, color="grey", ls=":", lw=1)
        ax.text(mu, ax.get_ylim()[1], f"FI {fi} × 0.6", rotation=90, va="top", ha="right",
                fontsize=7, color="grey")  # fmt: skip
    ax.set_xscale("symlog", linthresh=0.1)
    ax.set_xlabel("ground friction μ (static = dynamic)")
    ax.set_ylabel("return per episode (thesis scale)")
    title = "Return against friction (mean ± 95 % CI over seeds; thin: seeds"
    ax.set_title(title + ("; ×: thesis at its FI" if thesis else "") + ")", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_outputs(results: list[dict[str, Any]], out: Path, seed: int) -> str:
    out.mkdir(parents=True, exist_ok=True)
    num_envs = results[0]["return"].size
    text, _ = build_tables(results, "return")
    falls, _ = build_tables(results, "fell")
    legend = table_legend(num_envs, 1, f"{seed} at every μ")
    md = (f"# Friction sweep: return against μ\n\nRegenerate with `python "
          f"training/friction_sweep.py --tables --out {out}`.\n{text}\n{falls}\n{legend}\n"
          f"**Per run** (return; μ at half return = where the return first reaches half of "
          f"its best value on the grid)\n\n{per_run_table(results)}\n")  # fmt: skip
    (out / "table.md").write_text(md)
    plot_sweep(results, out / "sweep.png")
    return md


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    add_study_args(p, Path("docs/results/friction_sweep"))
    p.add_argument("--mu", nargs="+", type=float, default=list(DEFAULT_MU_GRID))
    a = p.parse_args(argv)
    bad = [m for m in a.mu if not 0.0 <= m <= 10.0]
    if bad:
        p.error(f"--mu values must be in [0, 10], got {bad}")
    results = run_or_load_study(
        p, a, lambda cache: sweep(a.runs, a.mu, a.envs, cache, a.seed), results_from_json
    )
    print(write_outputs(results, a.out, a.seed))
    return results


if __name__ == "__main__":
    run_cli(main, "friction_sweep.py")
