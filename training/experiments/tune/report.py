"""The search's results: trials.csv (committed), then a Markdown table and a PNG from it alone.

As the thesis did for Tables 3.3/3.4 (§3.6): per configuration, the maximum of each seed's
training curve (here the mean return over RETURN_WINDOW iterations, thesis reward scale), then
the mean and the 95 % confidence interval over the seeds. The thesis's numbers stand beside ours.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from training.experiments.tune.setup import PARAMS, RETURN_WINDOW, TuneSetup, config_label

# Thesis Tables 3.3 and 3.4 ("Most promising configurations", 5 seeds each, max training reward,
# mean ± 95 % CI; IsaacLab, 4096 envs, ~40 min a seed on an RTX 4090). Selected (Table 3.5):
# Concat 2c-8h-128s, Hidden 1c-48h-64s.
THESIS = {
    "3.3 (PPO-RNN-Concat)": {"2c-16h-256s": (22.65, 0.10), "1c-48h-64s": (22.68, 0.21),
                             "2c-8h-256s": (22.43, 0.16), "2c-8h-128s": (22.28, 0.22)},
    "3.4 (PPO-RNN-Hidden)": {"1c-112h-128s": (12.43, 0.83), "1c-80h-128s": (16.33, 1.45),
                             "1c-48h-64s": (20.19, 2.52), "1c-128h-256s": (13.20, 1.03)},
}  # fmt: skip
FIELDS = (*PARAMS, "seed", "iterations", "env_steps", "max_return", "final_return")


def collect(runs: Path) -> list[dict]:
    """One record per trial directory that logged at least one finished episode."""
    out = []
    for params_file in sorted(runs.glob("*/params.json")):
        rows = list(csv.DictReader((params_file.parent / "progress.csv").open()))
        returns = [float(r["episode_return"]) for r in rows if r["episode_return"]]
        if not returns:
            continue
        smooth = [np.mean(returns[max(0, i - RETURN_WINDOW + 1) : i + 1])
                  for i in range(len(returns))]  # fmt: skip
        last = rows[-1]
        out.append({**json.loads(params_file.read_text()), "iterations": int(last["iteration"]),
                    "env_steps": int(last["env_steps"]),
                    "max_return": round(float(max(smooth)), 3),
                    "final_return": round(float(smooth[-1]), 3)})  # fmt: skip
    return out


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t; nan for one value)."""
    from scipy import stats

    n = len(values)
    if n < 2:
        return float(np.mean(values)), float("nan")
    half = stats.t.ppf(0.975, n - 1) * np.std(values, ddof=1) / np.sqrt(n)
    return float(np.mean(values)), float(half)


def table_md(setup: TuneSetup, trials: list[dict]) -> str:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for t in trials:
        groups[tuple(t[k] for k in PARAMS)].append(t)
    rows = []
    for key, ts in groups.items():
        params = dict(zip(PARAMS, key))
        m, ci = mean_ci([t["max_return"] for t in ts])
        steps = " / ".join(_samples(t["env_steps"]) for t in sorted(ts, key=lambda t: t["seed"]))
        spread = "–" if np.isnan(ci) else f"{ci:.2f}"
        rows.append((m, f"| {config_label(params)} | {params['learning_rate']:.2e} | {len(ts)} | "
                        f"{m:.2f} ± {spread} | {steps} |"))  # fmt: skip
    lines = [
        f"# GRU search {setup.name}: {setup.algo}, train {setup.train}\n",
        *([f"**{setup.note}**\n"] if setup.note else []),
        f"{len(groups)} configurations, {len(trials)} trials ({setup.seeds} seeds a configuration,"
        f" budget {_samples(setup.steps)} samples a trial; ASHA stops trailing trials early)."
        " Max of each seed's training return (mean over"
        f" {RETURN_WINDOW} iterations, thesis reward scale), mean ± 95 % CI over seeds. "
        "A seed with fewer samples than the budget was stopped by ASHA. Regenerate with"
        " `python training/tune.py --tables`.\n",
        "| GRU (layers c - hidden h - sequence s) | learning rate | seeds | max return |"
        " samples per seed |",
        "|---|---|---|---|---|",
        *(r for _, r in sorted(rows, key=lambda r: -r[0])),
        "",
    ]
    for table, data in THESIS.items():
        lines += [f"**Thesis, Table {table}** (5 seeds, ~40 min a seed on an RTX 4090, 4096 envs;"
                  " max training reward, mean ± 95 % CI)\n",
                  "| " + " | ".join(data) + " |", "|" + "---|" * len(data),
                  "| " + " | ".join(f"{m:.2f} ± {c:.2f}" for m, c in data.values()) + " |",
                  ""]  # fmt: skip
    return "\n".join(lines)


def _samples(n: int) -> str:
    return f"{n / 1e6:.1f} M" if n >= 1_000_000 else f"{n / 1e3:.0f} k"


def plot(trials: list[dict], png: Path) -> None:
    """Max return of every trial against each searched parameter (one panel each)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PARAMS), figsize=(4 * len(PARAMS), 3.2), sharey=True)
    y = [t["max_return"] for t in trials]
    for ax, k in zip(axes, PARAMS):
        x = [t[k] for t in trials]
        ax.scatter(x, y, alpha=0.7)
        ax.set_xlabel(k)
        if k == "learning_rate":
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        elif k in ("gru_layers", "seq_len"):
            if k == "seq_len":
                ax.set_xscale("log", base=2)
            ax.set_xticks(sorted(set(x)), [str(v) for v in sorted(set(x))])
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("max training return")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def write(setup: TuneSetup, runs: Path, results: Path, docs: Path) -> list[Path]:
    """Refresh results/<name>/trials.csv from the run dirs (if any), then the table and plot."""
    trials_csv = results / "trials.csv"
    trials = collect(runs) if runs.exists() else []
    if trials:
        results.mkdir(parents=True, exist_ok=True)
        with trials_csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(trials)
    if not trials_csv.exists():
        return []
    trials = [{k: (float(v) if k in ("learning_rate", *FIELDS[-2:]) else int(v))
               for k, v in r.items()} for r in csv.DictReader(trials_csv.open())]  # fmt: skip
    docs.mkdir(parents=True, exist_ok=True)
    (docs / "table.md").write_text(table_md(setup, trials))
    plot(trials, docs / "returns.png")
    return [trials_csv, docs / "table.md", docs / "returns.png"]
