"""Does the GRU state carried over from the last episode help the next one? (RL²'s claim)

The thesis's RL² policies keep their GRU state across episode resets, so that what a robot learnt
about the ground in one episode is there at the start of the next. The campaign's tables evaluate
one episode per robot from a zeroed state, which measures what training with the carry-over
produced, not the carry-over itself. Here every robot walks E consecutive episodes on one ground;
a carried-over run keeps its GRU state across them (as in training), the `-reset` ablation and
PPO start every episode afresh. On a fixed FI ground the friction is the same in every episode,
so from episode 2 on a carried state holds information about it; RR redraws the friction at
every reset, so there the carried state describes a different ground.

Per run and ground: the mean return of each episode index, and the paired gain of the later
episodes over the first (per robot: mean of episodes 2..E minus episode 1; mean ± 95 % CI over
seeds per algorithm). PPO has no memory, so its gain is the noise floor of the comparison.
Results are cached per (run, ground) in `per_episode.json`; `--tables` rebuilds the outputs.

    python training/rl2_carryover.py runs/ppo_rr_s? runs/ppo_rnn_*_rr_s?
    python training/rl2_carryover.py --tables
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from training.evaluation.grounds import condition_arg, condition_sort_key
from training.evaluation.policy_source import load_policy
from training.evaluation.rollout import evaluate_run
from training.evaluation.stats import ci95
from training.evaluation.study import add_study_args, run_or_load_study
from training.evaluation.tables import ALGO_LABEL, ALGO_ORDER, algo_name
from training.rl.config import positive_int, run_cli

DEFAULT_GROUNDS = ("0.1", "1.0", "RR")
DEFAULT_EPISODES = 3


def later_episode_gain(result: dict[str, np.ndarray]) -> float:
    """Mean over robots of (mean return of episodes 2..E) − (return of episode 1)."""
    ret, robot, idx = result["return"], result["robot"], result["episode_index"]
    gains = []
    for r in np.unique(robot):
        mine = robot == r
        first, later = ret[mine & (idx == 0)], ret[mine & (idx > 0)]
        if first.size and later.size:
            gains.append(later.mean() - first[0])
    return float(np.mean(gains)) if gains else float("nan")


def run_all(
    runs: list[Path], grounds: list[str], num_envs: int, episodes: int, cache: Path, seed: int
) -> list[dict[str, Any]]:
    """Evaluate every (run, ground) not yet in `cache`; the cache is rewritten after each."""
    items = json.loads(cache.read_text()) if cache.exists() else []
    shapes = {(len(i["return"]), i["episodes"]) for i in items}
    if shapes - {(num_envs * episodes, episodes)}:
        raise ValueError(f"{cache} was made with other --envs/--episodes: use another --out")
    done = {(i["run"], i["test"]) for i in items}
    for run in runs:
        source = load_policy(run)
        algo = algo_name(source.info)
        for ground in grounds:
            if (str(run), ground) in done:
                continue
            r = evaluate_run(source, ground, num_envs, episodes, seed,
                             with_episode_index=True)  # fmt: skip
            item = {"run": str(run), "algo": algo, "test": ground, "episodes": episodes}
            item.update({k: [round(float(x), 4) for x in v] for k, v in r.items()})
            items.append(item)
            print(f"{run} {ground:>4}: gain of episodes 2..{episodes} over 1: "
                  f"{later_episode_gain(r):+.2f}", flush=True)  # fmt: skip
            cache.parent.mkdir(parents=True, exist_ok=True)
            cache.write_text(json.dumps(items))
    return items


def _arrays(item: dict[str, Any]) -> dict[str, np.ndarray]:
    return {k: np.asarray(item[k]) for k in ("return", "robot", "episode_index", "fell")}


def tables(items: list[dict[str, Any]]) -> str:
    """Markdown: per ground, per algorithm, return by episode index and the later-episode gain."""
    episodes = max(i["episodes"] for i in items)
    cells: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for i in items:
        cells[(i["test"], i["algo"])].append(_arrays(i))
    grounds = sorted({g for g, _ in cells}, key=condition_sort_key)
    present = {a for _, a in cells}
    algos = [a for a in ALGO_ORDER if a in present] + sorted(present - set(ALGO_ORDER))
    head = ["ground", "algorithm", "seeds"] + [f"episode {k + 1}" for k in range(episodes)]
    head.append(f"gain of episodes 2–{episodes} over 1")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in grounds:
        for a in algos:
            seeds = cells.get((g, a))
            if not seeds:
                continue
            row = [g, ALGO_LABEL.get(a, a), str(len(seeds))]
            for k in range(episodes):
                per_seed = np.array([s["return"][s["episode_index"] == k].mean() for s in seeds])
                row.append(_fmt(per_seed))
            row.append(_fmt(np.array([later_episode_gain(s) for s in seeds]), signed=True))
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _fmt(values: np.ndarray, signed: bool = False) -> str:
    mean, half = ci95(values)
    text = f"{mean:+.2f}" if signed else f"{mean:.2f}"
    return text + (f" ± {half:.2f}" if values.size >= 2 else " (1 seed)")


def per_run_table(items: list[dict[str, Any]]) -> str:
    lines = ["| run | ground | gain of the later episodes | falls, episode 1 → later |",
             "|---|---|---|---|"]  # fmt: skip
    order = {a: n for n, a in enumerate(ALGO_ORDER)}
    for i in sorted(items, key=lambda i: (order.get(i["algo"], 99), i["run"],
                                          condition_sort_key(i["test"]))):  # fmt: skip
        s = _arrays(i)
        first, later = s["fell"][s["episode_index"] == 0], s["fell"][s["episode_index"] > 0]
        lines.append(f"| {Path(i['run']).name} | {i['test']} | {later_episode_gain(s):+.2f} | "
                     f"{first.mean():.2f} → {later.mean():.2f} |")  # fmt: skip
    return "\n".join(lines)


def write_outputs(items: list[dict[str, Any]], out: Path, seed: int) -> str:
    out.mkdir(parents=True, exist_ok=True)
    episodes = max(i["episodes"] for i in items)
    num_envs = len(items[0]["return"]) // episodes
    md = (
        f"# RL² carry-over: does the last episode's GRU state help the next?\n\n"
        f"Regenerate with `python training/rl2_carryover.py --tables --out {out}`. "
        f"K = {num_envs} robots × {episodes} consecutive episodes of 20 s per run and ground, "
        f"evaluation seed {seed}; return on the thesis scale, mean ± 95 % CI over seeds "
        f"(t-distribution).\n\n{tables(items)}\n\n**Per run**\n\n{per_run_table(items)}\n"
    )
    (out / "table.md").write_text(md)
    return md


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    add_study_args(p, Path("docs/results/rl2_carryover"))
    p.add_argument("--grounds", nargs="+", type=condition_arg, default=list(DEFAULT_GROUNDS))
    p.add_argument(
        "--episodes", type=positive_int, default=DEFAULT_EPISODES, help="per robot (>= 2)"
    )
    a = p.parse_args(argv)
    if a.episodes < 2:
        p.error("--episodes must be >= 2: the carry-over acts from the second episode on")
    items = run_or_load_study(
        p, a, lambda cache: run_all(a.runs, a.grounds, a.envs, a.episodes, cache, a.seed)
    )
    print(write_outputs(items, a.out, a.seed))
    return items


if __name__ == "__main__":
    run_cli(main, "rl2_carryover.py")
