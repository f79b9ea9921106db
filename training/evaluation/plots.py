"""Learning curves of training runs (PNG), grouped by algorithm and training condition."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from training.evaluation.policy_source import load_policy
from training.evaluation.stats import t95_half_width
from training.evaluation.tables import ALGO_LABEL, algo_name, train_label


def learning_curve(progress_csv: Path, metric: str, x_key: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of one run's progress.csv column; empty cells (no episode ended yet) are NaN."""
    rows = list(csv.DictReader(progress_csv.open()))
    x = np.array([float(r[x_key]) for r in rows])
    y = np.array([float(r[metric]) if r.get(metric) else np.nan for r in rows])
    return x, y


def plot_curves(
    groups: dict[str, list[tuple[np.ndarray, np.ndarray]]],
    path: Path,
    metric: str = "episode_return",
    x_key: str = "env_steps",
    smooth_iterations: int = 10,
) -> None:
    """One line per group: mean across its seeds, each seed as a thin line of the same colour, and
    the shaded 95 % t-interval from 3 seeds on (with 2, t = 12.7 makes a band that covers the
    axis and hides the seeds).

    Each run is first smoothed by a trailing median over `smooth_iterations` logged iterations: one
    iteration's return is the mean of the few episodes that happened to end in it, and without
    smoothing that noise, not the spread between seeds, sets the width of the band.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    scale = 1e6 if x_key == "env_steps" else 60.0
    for label, curves in sorted(groups.items()):
        grid = np.linspace(0, min(c[0].max() for c in curves), 200)
        ys = np.stack([
            np.interp(grid, x[~np.isnan(y)], trailing_median(y[~np.isnan(y)], smooth_iterations))
            for x, y in curves
        ])  # fmt: skip
        mean = ys.mean(0)
        n = len(curves)
        (line,) = ax.plot(grid / scale, mean, label=f"{label} ({n} seed{'s' * (n > 1)})")
        if n > 1:
            for y in ys:
                ax.plot(grid / scale, y, color=line.get_color(), linewidth=0.6, alpha=0.5)
        if n > 2:
            half = t95_half_width(ys.std(0, ddof=1), n)
            band = (mean - half, mean + half)
            ax.fill_between(grid / scale, *band, color=line.get_color(), alpha=0.2)
    _clip_outliers(ax, [y for curves in groups.values() for _, y in curves])
    ax.set_xlabel("env steps (millions)" if x_key == "env_steps" else "training wall-clock (min)")
    if smooth_iterations > 1:
        ax.set_title(f"trailing median over {smooth_iterations} iterations per run", fontsize=8)
    ax.set_ylabel(
        metric.replace("_", " ") + (" (thesis scale)" if metric == "episode_return" else "")
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def trailing_median(y: np.ndarray, window: int) -> np.ndarray:
    """Median of each value and the `window - 1` before it (fewer at the start); a median so that
    one absurd logged value (a diverged world's step) does not drag `window` points with it.
    """
    if window <= 1:
        return y
    return np.array([np.median(y[max(0, i + 1 - window) : i + 1]) for i in range(y.size)])


def _clip_outliers(ax: Any, ys: list[np.ndarray]) -> None:
    """Keep a single absurd logged value (e.g. a diverged world's step) from flattening the plot:
    limit the y-axis to the 1st-99th percentile range, widened, and say how many points it hides.
    """
    y = np.concatenate([v[np.isfinite(v)] for v in ys]) if ys else np.zeros(0)
    if y.size < 10:
        return
    lo, hi = np.percentile(y, [1, 99])
    span = max(hi - lo, 1e-9)
    bottom, top = lo - 0.5 * span, hi + 0.5 * span
    hidden = int(((y < bottom) | (y > top)).sum())
    if hidden:
        ax.set_ylim(bottom, top)
        ax.annotate(f"{hidden} logged point(s) outside the axis", (0.01, 0.01),
                    xycoords="axes fraction", fontsize=7)  # fmt: skip


def plot_learning_curves(
    run_dirs: list[Path], path: Path, metric: str = "episode_return", x_key: str = "env_steps"
) -> None:
    """Learning curves of `metric` vs env steps (or wall_s) per (algo, train); see plot_curves."""
    groups = defaultdict(list)
    for d in run_dirs:
        data = load_policy(d).info
        name = algo_name(data)
        label = f"{ALGO_LABEL.get(name, name)} (train {train_label(data)})"
        groups[label].append(learning_curve(d / "progress.csv", metric, x_key))
    plot_curves(groups, path, metric, x_key)
