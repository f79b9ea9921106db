"""Evaluate trained runs on the six test conditions and write the thesis-style tables.

For every run directory (one seed of one algorithm) and every test condition (FI 0.0, 0.1, 0.5,
1.0, RR, RI; or, with --conditions, the rough terrains of Table 4.8) this runs K robots for a
fixed number of episodes with fixed evaluation seeds, deterministic (mean) actions, and the GRU
state zeroed once at the start of the trial and then carried across episodes (RL², if the run
was trained that way). Returns are on the thesis scale.

Tables (Markdown + CSV), one block per training condition, rows = test conditions:
mean ± 95 % CI over seeds (t-distribution, n-1 dof); with a single seed the CI is over episodes
and marked †. Bold = best mean of the row; '*' = not significantly different from the best
(Welch's two-sided t-test, α = 0.05, on the per-seed means; identical spread-free values count
as equivalent). "vs. PPO" = (algo − PPO) / |PPO|, "–" (or "0 %" if both are) where PPO is 0;
on rough terrain those columns are the thesis's Table 4.9 (relative improvement over PPO).
Every per-episode value is written to per_episode.json, so `--from-json` rebuilds the tables
without simulating again.

    python training/evaluate.py runs/ppo_rr_s* runs/ppo_rnn_concat_rr_s* --out results/ --plot
    python training/evaluate.py runs/*_mixed_s* --conditions mixed boxes pyramid_slope \
        pyramid_slope_inv random_rough --out results/rough

`--height-scan flat` evaluates PPO-Sensor runs with every scan point reading the ground height
under the base (algo "ppo-sensor-flat-scan"): whatever return that costs is what the policy gets
from seeing the terrain's shape.
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import stats

from rl2_controller.observation import PROPRIO_OBS_DIM
from terrain_manager.friction import FrictionSchedule, ScheduleEntry
from terrain_manager.height_scan import height_scan
from training.config import ConfigError, from_dict, positive_int, run_cli
from training.locomotion_env import EnvConfig, LocomotionEnv
from training.policy_source import PolicySource, load_policy, policy_file
from training.train import FRICTIONS, TERRAINS, make_actuator

# Table 4.8's rows: the rough test terrains.
TEST_TERRAINS = ("mixed", "boxes", "pyramid_slope", "pyramid_slope_inv", "random_rough")
CONDITIONS = (*FRICTIONS, *TEST_TERRAINS)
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
# --height-scan: what a PPO-Sensor policy sees. "flat" is the ablation that asks whether the
# policy uses the terrain's shape: every point reads the ground height under the base.
SCAN_MODES = ("terrain", "flat")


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


MU_PREFIX = "mu"  # "mu0.06": a constant-friction test ground


def mu_condition(mu: float) -> str:
    """The test-condition name of a constant-μ ground."""
    return f"{MU_PREFIX}{mu:g}"


def constant_mu(condition: str) -> float | None:
    """μ of a "mu<value>" test condition, e.g. "mu0.06"; None for any other condition name.

    One MuJoCo coefficient (static = dynamic) for the whole episode: the grounds between the
    thesis's FI values that `friction_sweep.py` probes. "mu0.1" is the same ground as FI 0.1.
    """
    if not condition.startswith(MU_PREFIX):
        return None
    try:
        mu = float(condition[len(MU_PREFIX) :])
    except ValueError:
        mu = float("nan")
    if not 0.0 <= mu <= 10.0:
        raise ConfigError(f"friction condition {condition!r}: expected mu<0..10>, e.g. mu0.06")
    return mu


def condition_env_config(train_env: dict[str, Any], condition: str) -> EnvConfig:
    """The run's env config with one test condition applied.

    A friction condition (or "mu<value>") keeps the run's ground; a terrain condition keeps the
    run's friction and spreads the robots evenly over all difficulty levels of that terrain,
    without curriculum.
    """
    env = dict(train_env)
    env["only_positive_rewards"] = False
    mu = constant_mu(condition)
    if condition in FRICTIONS:
        env["friction"] = condition
    elif mu is not None:
        env["friction"] = FrictionSchedule((ScheduleEntry(0.0, mu, mu),))
    elif condition in TERRAINS and condition != "flat":
        terrain = dict(env.get("terrain") or {})
        levels = int(terrain.get("num_levels", 5))
        terrain.update(kind=condition, curriculum=False, max_init_level=levels - 1)
        env["terrain"] = terrain
    else:
        raise ConfigError(
            f"unknown test condition {condition!r}; expected one of {CONDITIONS} or mu<value>"
        )
    return from_dict(EnvConfig, env)


EVAL_SEED = 10_000
RUNS_HELP = "run directories, checkpoint files, policy directories or exported policy.pt files"


def evaluate_run(
    checkpoint: Path | PolicySource,
    condition: str,
    num_envs: int,
    episodes_per_env: int = 1,
    seed: int = EVAL_SEED,
    actuator: str | None = None,
    scan: str = "terrain",
    with_episode_index: bool = False,
) -> dict[str, np.ndarray]:
    """Per-episode returns, tracking errors and falls of one policy on one condition.

    `checkpoint`: a run directory, checkpoint file, shipped policy directory or exported .pt
    (training.policy_source), or an already loaded PolicySource.
    `actuator` overrides the one the run was trained with (e.g. "sea" for hardware mode).
    `scan="flat"` replaces a PPO-Sensor policy's height scan by `flat_ground_scan`.
    `with_episode_index` adds "robot" and "episode_index" (0 = the robot's first episode).
    """
    source = checkpoint if isinstance(checkpoint, PolicySource) else load_policy(checkpoint)
    meta = source.metadata
    env_cfg = condition_env_config(source.train_config["env"], condition)
    if scan not in SCAN_MODES:
        raise ConfigError(f"scan must be one of {SCAN_MODES}, got {scan!r}")
    if scan == "flat" and not env_cfg.height_scan:
        raise ConfigError(
            f"{source.path}: scan='flat' needs a policy trained with the height scan"
        )
    drive = make_actuator(actuator or source.actuator, num_envs)
    env = LocomotionEnv(env_cfg, num_envs, drive, seed=seed)
    actor = source.actor(num_envs)
    carry = meta["rl2_carry_hidden"]
    done_count = np.zeros(num_envs, dtype=int)
    out: dict[str, list] = {"return": [], "lin_vel_error_m_s": [], "fell": []}
    robot, episode_index = [], []
    obs = env.reset()  # hidden state starts at zero: the start of the trial
    while done_count.min() < episodes_per_env:
        if scan == "flat":
            obs = flat_ground_scan(env, obs)
        obs, _, term, trunc, info = env.step(actor.act(obs))
        ended = term | trunc
        if not carry:
            actor.reset(ended)
        ep = info.get("episode")
        if ep is not None:
            keep = done_count[ep["env_ids"]] < episodes_per_env
            out["return"] += list(ep["return"][keep])
            out["lin_vel_error_m_s"] += list(ep["lin_vel_error_m_s"][keep])
            out["fell"] += list(ep["fell"][keep].astype(float))
            robot += list(ep["env_ids"][keep])
            episode_index += list(done_count[ep["env_ids"][keep]])
        done_count += ended
    result = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    if with_episode_index:
        result["robot"] = np.asarray(robot, dtype=int)
        result["episode_index"] = np.asarray(episode_index, dtype=int)
    return result


def flat_ground_scan(env: LocomotionEnv, obs: np.ndarray) -> np.ndarray:
    """`obs` with the height scan of a flat plane at the ground height under each base.

    The policy keeps its height above the ground but loses the terrain's shape; the points read
    the scan's value for that height without observation noise.
    """
    base = env.world.base_pos_w.copy()
    if env.terrain is not None:
        base[:, 2] -= env.terrain.height_at(base[:, 0], base[:, 1])
    out = obs.copy()
    out[:, PROPRIO_OBS_DIM:] = height_scan(None, base, np.zeros(len(base)))
    return out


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
    if np.ptp(a) == 0 and np.ptp(b) == 0:  # no spread: the t-test is undefined (p = nan)
        return bool(a[0] == b[0])
    return bool(stats.ttest_ind(a, b, equal_var=False).pvalue >= 0.05)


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
                elif _equivalent(vals, summary[best][2]):
                    txt += "*"
                row_md.append(txt)
                row_csv.update({f"{a}_mean": m, f"{a}_ci95": h, f"{a}_n": len(vals)})
                if a != "ppo" and "ppo" in summary:
                    ppo = summary["ppo"][0]
                    pct = 100.0 * (m - ppo) / abs(ppo) if ppo else float("nan")
                    # PPO at exactly 0 (e.g. no falls): a ratio is undefined, say so plainly.
                    row_md.append(f"{pct:+.0f} %" if ppo else "0 %" if m == 0 else "–")
                    row_csv[f"{a}_vs_ppo_pct"] = pct
            lines.append("| " + " | ".join(row_md) + " |")
            rows.append(row_csv)
    return "\n".join(lines), rows


def _metric_title(metric: str) -> str:
    return {"return": "total reward per episode (thesis scale)",
            "lin_vel_error_m_s": "velocity-tracking error (m/s)",
            "fell": "falls per episode"}[metric]  # fmt: skip


def condition_sort_key(c: str) -> tuple[int, float, str]:
    """Table order: the thesis's conditions first, then mu<value> grounds by μ."""
    if c in CONDITIONS:
        return (CONDITIONS.index(c), 0.0, c)
    try:
        return (len(CONDITIONS), constant_mu(c) or 0.0, c)  # mu conditions by value
    except ValueError:
        return (len(CONDITIONS), 0.0, c)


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
            half = stats.t.ppf(0.975, n - 1) * ys.std(0, ddof=1) / np.sqrt(n)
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


def checkpoint_of(run: Path) -> Path:
    """A run directory's last checkpoint (a checkpoint file is taken as it is).

    The campaign's view of a run; the evaluation tools read any policy via load_policy.
    """
    return run if run.is_file() else run / "checkpoints" / "last.pt"


def evaluate_runs(
    runs: list[Path],
    conditions: list[str],
    num_envs: int,
    episodes_per_env: int = 1,
    seed: int = EVAL_SEED,
    log: bool = True,
    scan: str = "terrain",
) -> list[dict[str, Any]]:
    """Per-episode results of every run on every condition (condition i uses seed + i)."""
    results = []
    for run in runs:
        source = load_policy(run)
        algo, train = algo_name(source.info), train_label(source.info)
        if scan == "flat":
            algo = f"{algo}-flat-scan"
        for i, cond in enumerate(conditions):
            r = evaluate_run(source, cond, num_envs, episodes_per_env, seed + i, scan=scan)
            results.append({"run": str(run), "algo": algo, "train": train, "test": cond, **r})
            if log:
                print(
                    f"{run} {cond:>4}: return {r['return'].mean():6.2f}  "
                    f"err {r['lin_vel_error_m_s'].mean():.3f} m/s  falls {r['fell'].mean():.2f}"
                )
    return results


def results_to_json(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-episode values as plain lists (4 decimals): the file the tables can be rebuilt from."""
    return [{k: ([round(float(x), 4) for x in v] if isinstance(v, np.ndarray) else v)
             for k, v in r.items()} for r in results]  # fmt: skip


def results_from_json(items: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: (np.asarray(v, dtype=float) if k in METRICS else v) for k, v in r.items()}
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
        _write_csv(out / f"table_{metric}.csv", rows)
    text = "\n".join(md) + "\n" + legend
    (out / "table.md").write_text(text)
    per_run = [{k: (float(v.mean()) if isinstance(v, np.ndarray) else v) for k, v in r.items()}
               for r in results]  # fmt: skip
    _write_csv(out / "per_run.csv", per_run)
    (out / "per_run.json").write_text(json.dumps(per_run, indent=1))
    if episodes:
        (out / "per_episode.json").write_text(json.dumps(results_to_json(results)))
    return text


def table_legend(num_envs: int | str, episodes_per_env: int | str, seed: int | str) -> str:
    return ("\nmean ± 95 % CI over seeds (t-distribution); † = some algorithm of the row has one "
            "seed, so every cell of that row gives the CI over its pooled episodes. "
            "**bold** = best of the row; * = not significantly different from the best "
            f"(Welch's t-test, α = 0.05). K = {num_envs} robots × {episodes_per_env} "
            f"episode(s), evaluation seed {seed}.\n")  # fmt: skip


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
    if a.video:  # rendering lives in anymal_bringup.eval_video (issue #39)
        from anymal_bringup.eval_video import render_eval_videos

        render_eval_videos(a.runs, a.conditions, a.video, a.out, a.seed)
    if a.plot:
        dirs = [r for r in a.runs if r.is_dir() and (r / "progress.csv").exists()]
        if dirs:
            plot_learning_curves(dirs, a.out / "learning_curves.png")
            plot_learning_curves(dirs, a.out / "learning_curves_wall.png", x_key="wall_s")
            plot_learning_curves(dirs, a.out / "tracking_error.png", "lin_vel_error_m_s")
    return results


def add_study_args(p: argparse.ArgumentParser, default_out: Path) -> None:
    """Arguments of the evaluation studies that cache per-episode results in <out>."""
    p.add_argument("runs", nargs="*", type=Path, help=RUNS_HELP)
    p.add_argument("--envs", type=positive_int, default=128, help="robots per run and condition")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="evaluation seed (fixed)")
    p.add_argument("--out", type=Path, default=default_out)
    p.add_argument("--tables", action="store_true", help="only rebuild outputs from the cache")


def run_or_load_study(
    p: argparse.ArgumentParser,
    a: argparse.Namespace,
    run: Callable[[Path], list[dict[str, Any]]],
    load: Callable[[list], list[dict[str, Any]]] = list,
) -> list[dict[str, Any]]:
    """`run(cache)` for the given runs, or with --tables `load` the cache <out>/per_episode.json.

    Bad arguments and a cache made with other settings (`run` raises ValueError) are CLI errors.
    """
    if not a.runs and not a.tables:
        p.error("give run directories, or --tables to rebuild from the cache")
    missing = [str(r) for r in a.runs if policy_file(r) is None]
    if missing:
        p.error(f"no checkpoint or exported policy for {missing}")
    torch.set_num_threads(1)
    cache = a.out / "per_episode.json"
    if a.tables:
        if not cache.exists():
            p.error(f"{cache} does not exist: run the evaluation first")
        return load(json.loads(cache.read_text()))
    try:
        return run(cache)
    except ValueError as exc:
        p.error(str(exc))


def condition_arg(text: str) -> str:
    """The `--conditions` type: a name of CONDITIONS or mu<value>."""
    if text in CONDITIONS:
        return text
    try:
        if constant_mu(text) is not None:
            return text
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    raise argparse.ArgumentTypeError(f"{text!r}: expected one of {CONDITIONS} or mu<value>")


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("train", "test"), k))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    run_cli(main, "evaluate.py")
