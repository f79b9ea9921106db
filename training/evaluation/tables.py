"""Thesis-style tables (Markdown + CSV) from per-episode results, and the names in them.

One block per training condition, rows = test conditions: mean ± 95 % CI over seeds
(t-distribution, n-1 dof); with a single seed the CI is over episodes and marked †. Bold = best
mean of the row; '*' = not significantly different from the best (Welch's two-sided t-test,
α = 0.05, on the per-seed means; identical spread-free values count as equivalent). "vs. PPO" =
(algo − PPO) / |PPO|, "–" (or "0 %" if both are) where PPO is 0, followed by Welch's p against
PPO over the per-seed means once both have two seeds; on rough terrain those columns are the
thesis's Table 4.9 (relative improvement over PPO).
"""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from training import CONFIG_DIR
from training.evaluation.grounds import condition_sort_key, constant_mu
from training.evaluation.stats import ci95, equivalent, welch_p
from training.task.conditions import FRICTIONS

THESIS_TABLES = CONFIG_DIR / "thesis_tables.yaml"  # the thesis's published numbers
METRICS = ("return", "lin_vel_error_m_s", "fell")

ALGO_ORDER = (
    "ppo",
    "ppo-rnn-concat",
    "ppo-rnn-hidden",
    "ppo-sensor",
    "ppo-sensor-flat-scan",
    "ppo-rnn-concat-reset",
)
ALGO_LABEL = {
    "ppo": "PPO",
    "ppo-rnn-concat": "PPO-Concat",
    "ppo-rnn-hidden": "PPO-Hidden",
    "ppo-sensor": "PPO-Sensor",
    "ppo-sensor-flat-scan": "PPO-Sensor, scan of flat ground",
    "ppo-rnn-concat-reset": "PPO-Concat, GRU reset per episode",
}


def algo_name(data: dict) -> str:
    """The thesis's name of a run: PPO with the height scan is PPO-Sensor; a recurrent run
    whose GRU state is reset at every episode (no RL² carry-over) gets a '-reset' suffix.
    """
    meta = data["metadata"]
    if meta["algo"] == "ppo":
        sensor = bool(data["train_config"]["env"].get("height_scan", False))
        return "ppo-sensor" if sensor else "ppo"
    return meta["algo"] if meta["rl2_carry_hidden"] else f"{meta['algo']}-reset"


def train_label(data: dict) -> str:
    """What a run was trained on: its rough terrain if it had one, else its friction condition."""
    terrain = data["train_config"]["env"].get("terrain") or {}
    kind = terrain.get("kind", "flat")
    return kind if kind != "flat" else data["metadata"]["train_friction"]


def build_tables(results: list[dict[str, Any]], metric: str) -> tuple[str, list[dict]]:
    """Markdown text and CSV rows for one metric ("return", "lin_vel_error_m_s" or "fell")."""
    higher_is_better = metric == "return"
    by = defaultdict(lambda: defaultdict(list))  # (train, test) -> algo -> [per-seed values]
    episodes = defaultdict(lambda: defaultdict(list))
    for r in results:
        by[(r["train"], r["test"])][r["algo"]].append(float(r[metric].mean()))
        episodes[(r["train"], r["test"])][r["algo"]].append(r[metric])
    blocks = sorted({(k[0], k[1] in FRICTIONS) for k in by},
                    key=lambda b: (not b[1], condition_sort_key(b[0])))  # fmt: skip
    lines, rows = [], []
    for train, friction_tests in blocks:
        in_block = {k[1] for k in by if k[0] == train and (k[1] in FRICTIONS) == friction_tests}
        tests = sorted(in_block, key=condition_sort_key)
        present = {a for t in tests for a in by[(train, t)]}
        algos = [a for a in ALGO_ORDER if a in present] + sorted(present - set(ALGO_ORDER))
        mu_tests = all(constant_mu(t) is not None for t in tests)
        header = ["μ" if mu_tests else "FI" if friction_tests else "terrain"]
        for a in algos:
            header.append(ALGO_LABEL.get(a, a))
            if a != "ppo" and "ppo" in algos:
                header.append("vs. PPO")
        lines.append(f"\n**train {train}** — {_metric_title(metric)}\n")
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for test in tests:
            cell = by[(train, test)]
            # One level of interval per row: over seeds once every algorithm has two, else over
            # the pooled episodes for all (a 2-seed mean against 128 episodes is no comparison).
            over_seeds = min(len(cell[a]) for a in cell) >= 2
            summary = {}
            for a in algos:
                if a not in cell:
                    continue
                if over_seeds:
                    seeds = np.asarray(cell[a])
                    summary[a] = (*ci95(seeds), seeds, False)
                else:
                    eps = np.concatenate(episodes[(train, test)][a])
                    summary[a] = (*ci95(eps), eps, True)
            best = (max if higher_is_better else min)(summary, key=lambda k: summary[k][0])
            label = f"{constant_mu(test):g}" if mu_tests else test
            row_md, row_csv = [label], {"train": train, "test": test, "metric": metric}
            for a in algos:
                if a not in summary:
                    row_md.append("–")
                    continue
                m, h, vals, by_episode = summary[a]
                txt = f"{m:.2f} ± {h:.2f}{'†' if by_episode else ''}"
                if a == best:
                    txt = f"**{txt}**"
                elif equivalent(vals, summary[best][2]):
                    txt += "*"
                row_md.append(txt)
                row_csv.update({f"{a}_mean": m, f"{a}_ci95": h, f"{a}_n": len(vals)})
                if a != "ppo" and "ppo" in summary:
                    ppo = summary["ppo"][0]
                    pct = 100.0 * (m - ppo) / abs(ppo) if ppo else float("nan")
                    # PPO at exactly 0 (e.g. no falls): a ratio is undefined, say so plainly.
                    vs_ppo = f"{pct:+.0f} %" if ppo else "0 %" if m == 0 else "–"
                    row_csv[f"{a}_vs_ppo_pct"] = pct
                    if not by_episode:  # the test: Welch's p over seeds, not episodes
                        p = welch_p(vals, summary["ppo"][2])
                        vs_ppo += f" (p {p:.2f})"
                        row_csv[f"{a}_vs_ppo_p"] = p
                    row_md.append(vs_ppo)
            lines.append("| " + " | ".join(row_md) + " |")
            rows.append(row_csv)
    return "\n".join(lines), rows


def _metric_title(metric: str) -> str:
    return {"return": "total reward per episode (thesis scale)",
            "lin_vel_error_m_s": "velocity-tracking error (m/s)",
            "fell": "falls per episode"}[metric]  # fmt: skip


def results_to_json(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-episode values as plain lists (4 decimals): the file the tables can be rebuilt from."""
    return [{k: ([round(float(x), 4) for x in v] if isinstance(v, np.ndarray) else v)
             for k, v in r.items()} for r in results]  # fmt: skip


# Per-episode values beside the table metrics (older per_episode.json files lack them).
EPISODE_VALUES = (*METRICS, "three_legged")


def results_from_json(items: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: (np.asarray(v, dtype=float) if k in EPISODE_VALUES else v) for k, v in r.items()}
            for r in items]  # fmt: skip


def write_tables(
    results: list[dict[str, Any]], out: Path, legend: str, episodes: bool = True
) -> str:
    """table.md, table_<metric>.csv, per_run.{csv,json} and (if `episodes`) per_episode.json."""
    out.mkdir(parents=True, exist_ok=True)
    md = []
    for metric in METRICS:
        text, rows = build_tables(results, metric)
        md.append(text)
        write_csv(out / f"table_{metric}.csv", rows)
    text = "\n".join(md) + "\n" + legend
    (out / "table.md").write_text(text)
    per_run = [{k: (float(v.mean()) if isinstance(v, np.ndarray) else v) for k, v in r.items()}
               for r in results]  # fmt: skip
    write_csv(out / "per_run.csv", per_run)
    (out / "per_run.json").write_text(json.dumps(per_run, indent=1))
    if episodes:
        (out / "per_episode.json").write_text(json.dumps(results_to_json(results)))
    return text


def table_legend(num_envs: int | str, episodes_per_env: int | str, seed: int | str) -> str:
    return ("\nmean ± 95 % CI over seeds (t-distribution); † = some algorithm of the row has one "
            "seed, so every cell of that row gives the CI over its pooled episodes. "
            "**bold** = best of the row; * = not significantly different from the best "
            "(Welch's t-test, α = 0.05); (p …) after vs. PPO = Welch's p against PPO "
            f"over the per-seed means. K = {num_envs} robots × {episodes_per_env} "
            f"episode(s), evaluation seed {seed}.\n")  # fmt: skip


def write_csv(path: Path, rows: list[dict]) -> None:
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("train", "test"), k))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
