"""The campaign on Ray Tune: the campaign plans, Ray executes.

Each run that `campaign.py --list` shows as start / resume / evaluate becomes one Ray Tune trial,
and the trial does for that one run exactly what the plain driver does (Campaign.run on a
one-run campaign: unpark, train.py, evaluate, summary, keep_final). Nothing else changes: a
finished run is skipped because its summary exists, an interrupted one resumes from
runs/<run>/checkpoints/last.pt (our mechanism, not Tune's experiment restore, so the two drivers
can take turns on the same directories), and the tables are rebuilt from the summaries as before.

    python training/campaign.py --ray --only rr            # local Ray runtime, one run at a time
    python training/campaign.py --address auto --only rr   # an existing cluster, concurrent runs

Without --address the command starts a private local Ray runtime (its own temp dir, one logical
CPU, no dashboard) and stops it at the end; trials run one at a time because two trainings at once
on a 2-core machine are ~50x slower. With --address every trial asks for
training/configs/ray.yaml's `resources_per_trial` and Ray runs as many at once as the cluster
holds. A run that continues or fine-tunes another (`continues:`, `fine_tunes:`) waits for it: the
runs are submitted in waves, each wave what the plan allows once the previous wave has finished.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from training.experiments.campaign.plan import Experiment, load_campaign
from training.experiments.campaign.runs import Campaign
from training.rl.ray_runtime import (
    RAY_CONFIG,
    die_with_parent,
    ray_runtime,
    require_ray,
    resources_per_trial,
    tune_run_config,
)


# ---------------------------------------------------------------------------- the campaign
def one_run_campaign(campaign: Campaign, exp: Experiment, name: str) -> Campaign:
    """A Campaign holding only run `name` of `exp`, with the full campaign's test conditions and
    keep_final set: its run() then does for that run what the full driver does.
    """
    spec = next(s for s in exp.runs if s.name == name)
    one = Experiment(exp.name, exp.thesis_table, (spec,), campaign.tests_of(spec), exp.eval_envs,
                     exp.keep_final)  # fmt: skip
    sub = Campaign([one], campaign.runs_dir, campaign.results_dir, campaign.tables_dir,
                   campaign.parked_dir)  # fmt: skip
    sub.keeps_final = campaign.keeps_final
    return sub


def campaign_trial(config: dict[str, Any]) -> None:
    """One Ray Tune trial: one campaign run, trained (or resumed) and summarized.

    Reports {"run", "finished"}; finished is False when the deadline stopped it (checkpointed).
    """
    from ray import tune

    exp_name, run = config["job"]  # one grid axis of [experiment, run] pairs: none crossed
    campaign = Campaign(load_campaign(Path(config["campaign_yaml"])), *map(Path, config["dirs"]))
    exp = next(e for e in campaign.experiments if e.name == exp_name)
    sub = one_run_campaign(campaign, exp, run)
    sub.child_preexec = die_with_parent
    deadline = config["deadline"]  # epoch seconds: the monotonic clock is per machine
    minutes = None if deadline is None else (deadline - time.time()) / 60.0
    # Past the deadline, run() trains nothing but still evaluates a run whose budget is spent.
    finished = run in sub.run(stop_after_minutes=minutes)
    tune.report({"run": run, "finished": finished})


def _wave(
    campaign: Campaign, only: list[str] | None, max_runs: int | None, tried: set[str]
) -> list[tuple[Experiment, str, str]]:
    """(experiment, run, state) that can go now: not done, not waiting, not tried this call."""
    wave, trains = [], 0
    for exp, spec, state in campaign.plan(only):
        if state in ("done", "wait") or spec.name in tried:
            continue
        if state in ("start", "resume"):
            if max_runs is not None and trains >= max_runs:
                continue  # as campaign.run: finished runs further down still get evaluated
            trains += 1
        wave.append((exp, spec.name, state))
    return wave


def run_on_ray(
    campaign: Campaign,
    campaign_yaml: Path,
    only: list[str] | None = None,
    max_runs: int | None = None,
    stop_after_minutes: float | None = None,
    address: str | None = None,
    ray_config: Path = RAY_CONFIG,
) -> list[str]:
    """campaign.run() with each run a Ray Tune trial; returns the runs whose summary was written.

    Raises:
        RayUnavailableError: Ray missing or the cluster unreachable.
        RuntimeError: a trial failed (its error's last line, and where its log is).

    """
    require_ray()
    from ray import tune

    resources = resources_per_trial(ray_config)
    deadline = None if stop_after_minutes is None else time.time() + 60.0 * stop_after_minutes
    dirs = [str(d.resolve()) for d in (campaign.runs_dir, campaign.results_dir,
                                      campaign.tables_dir, campaign.parked_dir)]  # fmt: skip
    finished: list[str] = []
    tried: set[str] = set()
    trained = 0
    with ray_runtime(address) as local:
        # Locally one logical CPU and one trial at a time, whatever the config asks of a cluster.
        trainable = tune.with_resources(campaign_trial, {"CPU": 1.0} if local else resources)
        left = max_runs
        while wave := _wave(campaign, only, left, tried):
            for exp, name, state in wave:
                print(f"[campaign] ray trial {exp.name}/{name} ({state})", flush=True)
            tried |= {name for _, name, _ in wave}
            trained += sum(state in ("start", "resume") for _, _, state in wave)
            left = None if max_runs is None else max_runs - trained
            space = {
                "campaign_yaml": str(Path(campaign_yaml).resolve()),
                "dirs": dirs,
                "deadline": deadline,
                "job": tune.grid_search([[e.name, n] for e, n, _ in wave]),
            }
            tuner = tune.Tuner(
                trainable,
                param_space=space,
                tune_config=tune.TuneConfig(max_concurrent_trials=1 if local else None),
                run_config=tune_run_config(
                    campaign.runs_dir / "ray", f"campaign-{time.strftime('%Y%m%d-%H%M%S')}"
                ),
            )
            results = tuner.fit()
            errors = [r for r in results if r.error is not None]
            if errors:
                r = errors[0]
                last = str(r.error).strip().splitlines()[-1]
                raise RuntimeError(f"ray trial {r.config['job'][1]} failed: {last} ({r.path})")
            done = {r.metrics["run"] for r in results if r.metrics.get("finished")}
            finished += [n for _, n, _ in wave if n in done]
            if len(done) < len(wave):  # the deadline stopped a run; it saved a checkpoint
                print("[campaign] to go on on another machine: campaign.py --park, commit")
                break
    return finished
