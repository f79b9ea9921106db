"""The search's results: trials.csv (committed), then a Markdown table and a PNG from it alone.

The thesis ranked configurations by the maximum of each seed's training curve (Tables 3.3/3.4,
§3.6). At a reduced budget that maximum is the untrained start for every trial (its short
episodes cost little; the return first falls, then climbs), so the ranking here is the return
(mean over RETURN_WINDOW iterations, thesis reward scale) at ASHA's first rung, a point in
samples that every trial reaches, with the mean and 95 % CI over the seeds; the return at the full
budget (the trials ASHA kept) and the curve's maximum stand beside it, the thesis's numbers below.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from training.experiments.tune.setup import (
    PARAMS,
    RETURN_WINDOW,
    TuneSetup,
    config_label,
    grace_samples,
)

# Thesis Tables 3.3 and 3.4 ("Most promising configurations", 5 seeds each, max training reward,
# mean ± 95 % CI; IsaacLab, 4096 envs, ~40 min a seed on an RTX 4090). Selected (Table 3.5):
# Concat 2c-8h-128s, Hidden 1c-48h-64s.
THESIS = {
    "3.3 (PPO-RNN-Concat)": {"2c-16h-256s": (22.65, 0.10), "1c-48h-64s": (22.68, 0.21),
                             "2c-8h-256s": (22.43, 0.16), "2c-8h-128s": (22.28, 0.22)},
    "3.4 (PPO-RNN-Hidden)": {"1c-112h-128s": (12.43, 0.83), "1c-80h-128s": (16.33, 1.45),
                             "1c-48h-64s": (20.19, 2.52), "1c-128h-256s": (13.20, 1.03)},
}  # fmt: skip
RETURNS = ("rung_return", "final_return", "max_return")
FIELDS = (*PARAMS, "seed", "iterations", "env_steps", "max_return_iteration", *RETURNS)


def collect(runs: Path, rung_samples: int) -> list[dict]:
    """One record per trial directory that logged at least one finished episode."""
    out = []
    for params_file in sorted(runs.glob("*/params.json")):
        rows = list(csv.DictReader((params_file.parent / "progress.csv").open()))
        rows = [r for r in rows if r["episode_return"]]
        returns = [float(r["episode_return"]) for r in rows]
        if not returns:
            continue
        smooth = [np.mean(returns[max(0, i - RETURN_WINDOW + 1) : i + 1])
                  for i in range(len(returns))]  # fmt: skip
        last = rows[-1]
        at_rung = next((i for i, r in enumerate(rows) if int(r["env_steps"]) >= rung_samples),
                       len(rows) - 1)  # fmt: skip
        best = int(np.argmax(smooth))
        out.append({**json.loads(params_file.read_text()), "iterations": int(last["iteration"]),
                    "env_steps": int(last["env_steps"]),
                    "max_return_iteration": int(rows[best]["iteration"]),
                    "rung_return": round(float(smooth[at_rung]), 3),
                    "final_return": round(float(smooth[-1]), 3),
                    "max_return": round(float(smooth[best]), 3)})  # fmt: skip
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
        ts = sorted(ts, key=lambda t: t["seed"])
        m, ci = mean_ci([t["rung_return"] for t in ts])
        steps = " / ".join(_samples(t["env_steps"]) for t in ts)
        spread = "–" if np.isnan(ci) else f"{ci:.2f}"
        full = [f"{t['final_return']:.2f}" for t in ts if _ran_budget(t, setup.steps)]
        peaks = " / ".join(f"{t['max_return']:.2f} (it. {t['max_return_iteration']})" for t in ts)
        rows.append((m, f"| {config_label(params)} | {params['learning_rate']:.2e} | {len(ts)} | "
                        f"{m:.2f} ± {spread} | {' / '.join(full) or '–'} | {peaks} | "
                        f"{steps} |"))  # fmt: skip
    rung = _samples(grace_samples(setup))
    lines = [
        f"# GRU search {setup.name}: {setup.algo}, train {setup.train}\n",
        *([f"**{setup.note}**\n"] if setup.note else []),
        f"{len(groups)} configurations, {len(trials)} trials ({setup.seeds} seeds a configuration,"
        f" budget {_samples(setup.steps)} samples a trial; ASHA stops trailing trials early)."
        f" Ranked by the training return (mean over {RETURN_WINDOW} iterations, thesis reward"
        f" scale) at {rung} samples, ASHA's first rung, which every trial reaches: mean ± 95 % CI"
        " over seeds. Beside it the return at the full budget (the seeds ASHA let finish) and the"
        " maximum of each seed's curve with its iteration: the thesis's ranking metric, which at"
        " this budget is the untrained start (the return first falls, then climbs). A seed with"
        " fewer samples than the budget was stopped by ASHA. Regenerate with"
        " `python training/tune.py --tables`.\n",
        f"| GRU (layers c - hidden h - sequence s) | learning rate | seeds | return at {rung} |"
        " return at the budget | curve max (iteration) | samples per seed |",
        "|---|---|---|---|---|---|---|",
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


def _ran_budget(trial: dict, steps: int) -> bool:
    """True when one more iteration would have passed the budget (ASHA did not stop it)."""
    return trial["env_steps"] * (1 + 1 / trial["iterations"]) >= steps


def _samples(n: int) -> str:
    return f"{n / 1e6:.1f} M" if n >= 1_000_000 else f"{n / 1e3:.0f} k"


def plot(trials: list[dict], png: Path) -> None:
    """Every trial's return at ASHA's first rung against each searched parameter."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PARAMS), figsize=(4 * len(PARAMS), 3.2), sharey=True)
    y = [t["rung_return"] for t in trials]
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
    axes[0].set_ylabel("training return at the first rung")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def write(setup: TuneSetup, runs: Path, results: Path, docs: Path) -> list[Path]:
    """Refresh results/<name>/trials.csv from the run dirs (if any), then the table and plot."""
    trials_csv = results / "trials.csv"
    trials = collect(runs, grace_samples(setup)) if runs.exists() else []
    if trials:
        results.mkdir(parents=True, exist_ok=True)
        with trials_csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(trials)
    if not trials_csv.exists():
        return []
    header = csv.DictReader(trials_csv.open()).fieldnames or []
    if missing := [k for k in FIELDS if k not in header]:
        raise ValueError(
            f"{trials_csv} lacks {', '.join(missing)} (an older version wrote it): run the "
            "search again to rebuild it from its trials' logs"
        )
    trials = [{k: (float(v) if k in ("learning_rate", *RETURNS) else int(v))
               for k, v in r.items()} for r in csv.DictReader(trials_csv.open())]  # fmt: skip
    docs.mkdir(parents=True, exist_ok=True)
    (docs / "table.md").write_text(table_md(setup, trials))
    plot(trials, docs / "returns.png")
    return [trials_csv, docs / "table.md", docs / "returns.png"]
