"""Evaluate trained runs on the six test conditions and write the thesis-style tables.

For every run directory (one seed of one algorithm) and every test condition (FI 0.0, 0.1, 0.5,
1.0, RR, RI) this runs K robots for a fixed number of episodes with fixed evaluation seeds,
deterministic (mean) actions, and the GRU state zeroed once at the start of the trial and then
carried across episodes (RL², if the run was trained that way). Returns are on the thesis scale.

Tables (Markdown + CSV), one block per training condition, rows = test conditions:
mean ± 95 % CI over seeds (t-distribution, n-1 dof); with a single seed the CI is over episodes
and marked †. Bold = best mean of the row; '*' = not significantly different from the best
(Welch's two-sided t-test, α = 0.05, on the per-seed means). "vs. PPO" = (algo − PPO) / |PPO|.

    python training/evaluate.py runs/ppo_RR_s* runs/ppo-rnn-concat_RR_s* --out results/ --plot
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import stats

from rl2_controller.checkpoint import load_checkpoint, model_from_checkpoint
from training.config import from_dict
from training.locomotion_env import EnvConfig, LocomotionEnv
from training.train import FRICTIONS, make_actuator

ALGO_ORDER = ("ppo", "ppo-rnn-concat", "ppo-rnn-hidden", "ppo-sensor")
ALGO_LABEL = {
    "ppo": "PPO",
    "ppo-rnn-concat": "PPO-Concat",
    "ppo-rnn-hidden": "PPO-Hidden",
    "ppo-sensor": "PPO-Sensor",
}


def algo_name(data: dict) -> str:
    """The thesis's name of a run: PPO with the height scan is PPO-Sensor."""
    sensor = bool(data["train_config"]["env"].get("height_scan", False))
    return (
        "ppo-sensor" if sensor and data["metadata"]["algo"] == "ppo" else data["metadata"]["algo"]
    )


EVAL_SEED = 10_000


def evaluate_run(
    checkpoint: Path,
    condition: str,
    num_envs: int,
    episodes_per_env: int = 1,
    seed: int = EVAL_SEED,
) -> dict[str, np.ndarray]:
    """Per-episode returns, tracking errors and falls of one checkpoint on one condition."""
    data = load_checkpoint(checkpoint)
    meta = data["metadata"]
    env_data = dict(data["train_config"]["env"])
    env_data.update(friction=condition, only_positive_rewards=False)
    env_cfg = from_dict(EnvConfig, env_data)
    env = LocomotionEnv(env_cfg, num_envs, make_actuator(meta["actuator"], num_envs), seed=seed)
    model = model_from_checkpoint(data, num_envs).eval()
    carry = meta["rl2_carry_hidden"]
    done_count = np.zeros(num_envs, dtype=int)
    out: dict[str, list] = {"return": [], "lin_vel_error_m_s": [], "fell": []}
    obs = env.reset()  # hidden state starts at zero: the start of the trial
    with torch.inference_mode():
        while done_count.min() < episodes_per_env:
            mean, _ = model.step(model.normalizer(torch.from_numpy(obs)))
            obs, _, term, trunc, info = env.step(mean.numpy())
            ended = term | trunc
            if not carry:
                model.reset(torch.from_numpy(ended))
            ep = info.get("episode")
            if ep is not None:
                keep = done_count[ep["env_ids"]] < episodes_per_env
                out["return"] += list(ep["return"][keep])
                out["lin_vel_error_m_s"] += list(ep["lin_vel_error_m_s"][keep])
                out["fell"] += list(ep["fell"][keep].astype(float))
            done_count += ended
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def ci95(values: np.ndarray) -> tuple[float, float]:
    """(mean, half-width of the 95 % t-interval); half-width nan for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean()), float(half)


def _equivalent(a: np.ndarray, b: np.ndarray) -> bool:
    if a.size < 2 or b.size < 2:
        return False
    return bool(stats.ttest_ind(a, b, equal_var=False).pvalue >= 0.05)


def build_tables(results: list[dict[str, Any]], metric: str) -> tuple[str, list[dict]]:
    """Markdown text and CSV rows for one metric ("return", "lin_vel_error_m_s" or "fell")."""
    higher_is_better = metric == "return"
    by = defaultdict(lambda: defaultdict(list))  # (train, test) -> algo -> [per-seed values]
    episodes = defaultdict(lambda: defaultdict(list))
    for r in results:
        by[(r["train"], r["test"])][r["algo"]].append(float(r[metric].mean()))
        episodes[(r["train"], r["test"])][r["algo"]].append(r[metric])
    trains = sorted({k[0] for k in by}, key=_condition_key)
    lines, rows = [], []
    for train in trains:
        tests = sorted({k[1] for k in by if k[0] == train}, key=_condition_key)
        algos = [a for a in ALGO_ORDER if any(a in by[(train, t)] for t in tests)]
        header = ["FI"]
        for a in algos:
            header.append(ALGO_LABEL[a])
            if a != "ppo" and "ppo" in algos:
                header.append("vs. PPO")
        lines.append(f"\n**train {train}** — {_metric_title(metric)}\n")
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for test in tests:
            cell = by[(train, test)]
            summary = {}
            for a in algos:
                seeds = np.asarray(cell.get(a, []))
                if seeds.size >= 2:
                    summary[a] = (*ci95(seeds), seeds, False)
                elif seeds.size == 1:  # one seed: CI over its episodes
                    eps = np.concatenate(episodes[(train, test)][a])
                    summary[a] = (*ci95(eps), eps, True)
            best = (max if higher_is_better else min)(summary, key=lambda k: summary[k][0])
            row_md, row_csv = [test], {"train": train, "test": test, "metric": metric}
            for a in algos:
                if a not in summary:
                    row_md.append("–")
                    continue
                m, h, vals, by_episode = summary[a]
                txt = f"{m:.2f} ± {h:.2f}{'†' if by_episode else ''}"
                if a == best:
                    txt = f"**{txt}**"
                elif _equivalent(vals, summary[best][2]):
                    txt += "*"
                row_md.append(txt)
                row_csv.update({f"{a}_mean": m, f"{a}_ci95": h, f"{a}_n": len(vals)})
                if a != "ppo" and "ppo" in summary:
                    ppo = summary["ppo"][0]
                    pct = 100.0 * (m - ppo) / abs(ppo) if ppo else float("nan")
                    row_md.append(f"{pct:+.0f} %")
                    row_csv[f"{a}_vs_ppo_pct"] = pct
            lines.append("| " + " | ".join(row_md) + " |")
            rows.append(row_csv)
    return "\n".join(lines), rows


def _metric_title(metric: str) -> str:
    return {"return": "total reward per episode (thesis scale)",
            "lin_vel_error_m_s": "velocity-tracking error (m/s)",
            "fell": "falls per episode"}[metric]  # fmt: skip


def _condition_key(c: str) -> tuple[int, str]:
    return (FRICTIONS.index(c) if c in FRICTIONS else len(FRICTIONS), c)


def plot_learning_curves(
    run_dirs: list[Path], path: Path, metric: str = "episode_return", x_key: str = "env_steps"
) -> None:
    """Mean ± 95 % CI across seeds of `metric` vs env steps (or wall_s), per (algo, train)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = defaultdict(list)
    for d in run_dirs:
        data = load_checkpoint(_checkpoint_of(d))
        meta = data["metadata"]
        rows = list(csv.DictReader((d / "progress.csv").open()))
        x = np.array([float(r[x_key]) for r in rows])
        y = np.array([float(r[metric]) if r.get(metric) else np.nan for r in rows])
        groups[(algo_name(data), meta["train_friction"])].append((x, y))
    fig, ax = plt.subplots(figsize=(7, 4))
    for (algo, train), curves in sorted(groups.items()):
        grid = np.linspace(0, min(c[0].max() for c in curves), 200)
        ys = np.stack([np.interp(grid, x[~np.isnan(y)], y[~np.isnan(y)]) for x, y in curves])
        mean = ys.mean(0)
        label = f"{ALGO_LABEL[algo]} (train {train}, {len(curves)} seed{'s' * (len(curves) > 1)})"
        scale = 1e6 if x_key == "env_steps" else 60.0
        ax.plot(grid / scale, mean, label=label)
        if len(curves) > 1:
            half = stats.t.ppf(0.975, len(curves) - 1) * ys.std(0, ddof=1) / np.sqrt(len(curves))
            ax.fill_between(grid / scale, mean - half, mean + half, alpha=0.25)
    ax.set_xlabel("env steps (millions)" if x_key == "env_steps" else "training wall-clock (min)")
    ax.set_ylabel(
        metric.replace("_", " ") + (" (thesis scale)" if metric == "episode_return" else "")
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _checkpoint_of(run: Path) -> Path:
    return run if run.is_file() else run / "checkpoints" / "last.pt"


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run directories or checkpoint files")
    p.add_argument("--conditions", nargs="+", default=list(FRICTIONS), choices=FRICTIONS)
    p.add_argument("--envs", type=int, default=32, help="robots per condition (K)")
    p.add_argument("--episodes-per-env", type=int, default=1)
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="evaluation seed (fixed)")
    p.add_argument("--out", type=Path, default=Path("results"))
    p.add_argument("--plot", action="store_true", help="learning curves (PNG) from progress.csv")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    a.out.mkdir(parents=True, exist_ok=True)
    results = []
    for run in a.runs:
        data = load_checkpoint(_checkpoint_of(run))
        meta, algo = data["metadata"], algo_name(data)
        for i, cond in enumerate(a.conditions):
            r = evaluate_run(_checkpoint_of(run), cond, a.envs, a.episodes_per_env, a.seed + i)
            results.append({"run": str(run), "algo": algo, "train": meta["train_friction"],
                            "test": cond, **r})  # fmt: skip
            print(
                f"{run} {cond:>4}: return {r['return'].mean():6.2f}  "
                f"err {r['lin_vel_error_m_s'].mean():.3f} m/s  falls {r['fell'].mean():.2f}"
            )
    md = []
    for metric in ("return", "lin_vel_error_m_s", "fell"):
        text, rows = build_tables(results, metric)
        md.append(text)
        _write_csv(a.out / f"table_{metric}.csv", rows)
    legend = ("\nmean ± 95 % CI over seeds (t-distribution); † = one seed, CI over episodes. "
              "**bold** = best of the row; * = not significantly different from the best "
              f"(Welch's t-test, α = 0.05). K = {a.envs} robots × {a.episodes_per_env} "
              f"episode(s), evaluation seed {a.seed}.\n")  # fmt: skip
    (a.out / "table.md").write_text("\n".join(md) + "\n" + legend)
    per_run = [{k: (float(v.mean()) if isinstance(v, np.ndarray) else v) for k, v in r.items()}
               for r in results]  # fmt: skip
    _write_csv(a.out / "per_run.csv", per_run)
    (a.out / "per_run.json").write_text(json.dumps(per_run, indent=1))
    print("\n".join(md) + legend)
    if a.plot:
        dirs = [r for r in a.runs if r.is_dir() and (r / "progress.csv").exists()]
        if dirs:
            plot_learning_curves(dirs, a.out / "learning_curves.png")
            plot_learning_curves(dirs, a.out / "learning_curves_wall.png", x_key="wall_s")
            plot_learning_curves(dirs, a.out / "tracking_error.png", "lin_vel_error_m_s")
    return results


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("train", "test"), k))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
