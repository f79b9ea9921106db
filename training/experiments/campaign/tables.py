"""The campaign's tables: docs/results/<experiment>/ rebuilt from the committed summaries.

table.md (the thesis's numbers, then ours), training_progress.md, the CSVs and the learning-curve
PNGs; nothing here trains or evaluates.
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from training.evaluation.plots import learning_curve, plot_curves
from training.evaluation.rollout import EVAL_SEED
from training.evaluation.tables import (
    ALGO_LABEL,
    ALGO_ORDER,
    THESIS_TABLES,
    results_from_json,
    table_legend,
    write_tables,
)
from training.experiments.campaign.plan import Experiment, RunSpec
from training.task.conditions import FRICTIONS

# training_progress.md: where each run stood at each quarter of its budget, as the median over
# the logged iterations up to there (one iteration's return averages the few episodes it ended).
PROGRESS_FRACTIONS = (0.25, 0.5, 0.75, 1.0)


PROGRESS_WINDOW = 30


def thesis_table_md(table: str, algos: tuple[str, ...], tests: tuple[str, ...]) -> str:
    """The thesis's numbers for the same rows and algorithms, as a Markdown table ('' if none)."""
    facts = yaml.safe_load(THESIS_TABLES.read_text()) or {}
    data = facts.get(table)
    if not data:
        return ""
    cols = [a for a in ALGO_ORDER if a in algos and a in data]
    first = "FI" if all(t in FRICTIONS for t in tests) else "terrain"
    minutes = facts["minutes_per_seed"][table]
    per_seed = f"~{minutes} min" if minutes < 180 else f"~{minutes / 60:.0f} h"
    lines = [
        f"**Thesis, Table {table}** (10 seeds, {per_seed} per seed on an RTX 4090)\n",
        "| " + " | ".join([first, *(ALGO_LABEL[a] for a in cols)]) + " |",
        "|" + "---|" * (len(cols) + 1),
    ]
    for t in tests:
        cells = [f"{data[a][t][0]:.2f} ± {data[a][t][1]:.2f}" if t in data[a] else "–"
                 for a in cols]  # fmt: skip
        lines.append("| " + " | ".join([t, *cells]) + " |")
    return "\n".join(lines) + "\n\n**Ours**\n"


def experiment_tables(
    exp: Experiment, summary_dir: Callable[[RunSpec], Path], tables_dir: Path
) -> Path | None:
    """docs/results/<experiment>/ from the committed summaries (`summary_dir(run)`) alone; its
    table.md, or None if no run of the experiment has finished.
    """
    results, curves = [], defaultdict(list)
    runs = 0
    for spec in exp.runs:
        d = summary_dir(spec)
        if not (d / "summary.json").exists():
            continue
        runs += 1
        items = json.loads((d / "per_episode.json").read_text())
        results += results_from_json([r for r in items if r["test"] in exp.test])
        label = ALGO_LABEL.get(spec.algo, spec.algo)
        curves[label].append(d / "curve.csv")
    if not results:
        return None
    out = tables_dir / exp.name
    legend = table_legend(exp.eval_envs, 1, EVAL_SEED)
    text = write_tables(results, out, legend, episodes=False)
    algos = tuple(dict.fromkeys(spec.algo for spec in exp.runs))
    thesis = thesis_table_md(exp.thesis_table, algos, exp.test)
    (out / "table.md").write_text(_header(exp, summary_dir, runs) + "\n" + thesis + text)
    progress = {  # one column per run, grouped by algorithm
        f"{ALGO_LABEL.get(spec.algo, spec.algo)} s{spec.seed}": (summary_dir(spec) / "curve.csv")
        for spec in sorted(exp.runs, key=lambda r: (algos.index(r.algo), r.seed))
        if (summary_dir(spec) / "summary.json").exists()
    }
    (out / "training_progress.md").write_text(
        training_progress_md(progress, exp.runs[0].steps, exp.name)
    )
    for metric, x_key, png in (
        ("episode_return", "env_steps", "learning_curves.png"),
        ("episode_return", "wall_s", "learning_curves_wall.png"),
        ("lin_vel_error_m_s", "env_steps", "tracking_error.png"),
    ):
        groups = {k: [learning_curve(p, metric, x_key) for p in v] for k, v in curves.items()}
        plot_curves(groups, out / png, metric, x_key)
    return out / "table.md"


def _header(exp: Experiment, summary_dir: Callable[[RunSpec], Path], runs: int) -> str:
    rows = []
    for spec in exp.runs:
        f = summary_dir(spec) / "summary.json"
        if f.exists():
            s = json.loads(f.read_text())
            rows.append(
                f"| {spec.name} | {s['env_steps'] / 1e6:.1f} M | "
                f"{s['wall_clock_s'] / 60:.0f} min | {s['code_version']} |"
            )
    ground = "" if exp.runs[0].terrain == "flat" else f" on {exp.runs[0].terrain} terrain"
    return (
        f"# Experiment {exp.name} (thesis Table {exp.thesis_table}): train "
        f"{exp.runs[0].train}{ground}\n\n{runs} of {len(exp.runs)} runs finished. Regenerate "
        "with `python training/campaign.py --tables`.\n\n"
        "| run | samples | wall-clock | code |\n|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )


def training_progress_md(
    curves: dict[str, Path], budget: int, name: str, window: int = PROGRESS_WINDOW
) -> str:
    """Median training return / falls per episode of each run at each quarter of the budget: the
    final evaluation alone does not say whether a run was still climbing when its budget ran out.
    """
    logged = [list(csv.DictReader(path.open())) for path in curves.values()]
    rows = []
    for fraction in PROGRESS_FRACTIONS:
        cells, iteration = [], None
        for data in logged:
            upto = [r for r in data if float(r["env_steps"]) <= fraction * budget]
            # A quarter can fall between two logged iterations: the one just before it counts.
            if not upto or float(upto[-1]["env_steps"]) < fraction * budget * 0.99:
                cells.append("–")  # the run (its logged curve) does not reach this far
                continue
            last = upto[-window:]
            iteration = iteration or int(last[-1]["iteration"])
            ret, falls = (
                np.nanmedian([float(r[k]) if r[k] else np.nan for r in last])
                for k in ("episode_return", "fall_rate")
            )
            cells.append(f"{ret:.1f} / {falls:.2f}")
        where = f"{fraction * budget / 1e6:.1f} M" + (f" (it. {iteration})" if iteration else "")
        rows.append(f"| {where} | " + " | ".join(cells) + " |")
    return (
        f"# Experiment {name}: training progress\n\n"
        f"Median training return / falls per episode over the {window} logged iterations up to"
        " each quarter of the budget (`results/campaign/<run>/curve.csv`). Regenerate with"
        " `python training/campaign.py --tables`.\n\n"
        "| samples | "
        + " | ".join(curves)
        + " |\n|---|"
        + "---|" * len(curves)
        + "\n"
        + "\n".join(rows)
        + "\n"
    )
