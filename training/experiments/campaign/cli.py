"""The thesis's comparisons as one re-runnable command.

Each experiment of training/configs/campaign.yaml is one training condition, a few algorithms and
seeds, and one step budget shared by all of them. For every run, in priority order, the driver
  1. skips it if its summary is already committed under results/campaign/<run>/;
  2. otherwise resumes runs/<run>/ if a checkpoint is there, or starts it with training/train.py
     (one training process at a time, its output appended to runs/<run>.log);
  3. when the budget is spent, evaluates the run on the experiment's test conditions and writes
     the summary: summary.json (config, steps, wall-clock), curve.csv (learning curve) and
     per_episode.json (every evaluation episode, from which the tables are rebuilt).
Then it rebuilds docs/results/<experiment>/ (table.md, training_progress.md, CSVs, learning-curve
PNGs) from the committed summaries alone, so anyone can regenerate the published tables.

    python training/campaign.py                       # run what is missing, then the tables
    python training/campaign.py --list                # done / partial / missing per run
    python training/campaign.py --only rr --max-runs 1 --stop-after-minutes 170
    python training/campaign.py --tables              # tables and plots only, no training
    python training/campaign.py --re-evaluate --only v2_rr_balance_ft  # after an eval change
    python training/campaign.py --ray [--address auto]  # each run a Ray Tune trial (CLUSTER.md)

Ctrl-C, a SIGTERM to the driver (`kill`) or the --stop-after-minutes deadline stops the training
process, which saves a checkpoint; the next invocation resumes it. `runs/` is scratch that does not
leave the machine; to go on elsewhere (a fresh clone, another cluster node), `--park` copies each
stopped run's checkpoint and learning curve to results/in_progress/<run>/ (~1 MB a run, to
commit), and the driver resumes from there when runs/<run>/ is missing. A finished run's summary
replaces its parked copy.

    python training/campaign.py --park                # after a stop: carry the runs elsewhere

An experiment can continue another one with a larger budget (`continues:`, e.g. FI 0.1 trained
2.5x longer, as the thesis did): its runs resume the other experiment's finished runs, whose
final checkpoint is kept for that purpose in results/campaign/<run>/final/, instead of training
the first part again. The schedules depend on samples seen, not on the budget, so a continued run
is the same as one started with the larger budget. `keep_final: true` keeps an experiment's final
checkpoints in the same place even before anything continues it. An experiment can also
fine-tune another one (`fine_tunes:`): each of its runs starts from the other experiment's
finished run of the same algorithm and seed (its final model, `train.py --init-from`) with its
own config and budget, e.g. a changed reward on a policy that already walks.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from training import REPO
from training.experiments.campaign.plan import DEFAULT_CONFIG, load_campaign
from training.experiments.campaign.runs import Campaign, _raise_terminated
from training.rl.config import ConfigError, non_negative_int, one_line, positive_float


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    p.add_argument("--only", nargs="+", default=None, help="experiment names")
    p.add_argument(
        "--max-runs",
        type=non_negative_int,
        default=None,
        help="train at most N runs (0: only evaluate finished ones)",
    )
    p.add_argument(
        "--stop-after-minutes",
        type=positive_float,
        default=None,
        help="stop (checkpointing) the training run in progress after this long",
    )
    p.add_argument("--list", action="store_true", help="print the plan and exit")
    p.add_argument("--tables", action="store_true", help="only rebuild tables and plots")
    p.add_argument(
        "--re-evaluate",
        action="store_true",
        help="evaluate the finished runs again (after a change to the evaluation) from runs/<run>/"
        " or their kept final checkpoint, replacing their episodes; then the tables",
    )
    p.add_argument(
        "--park",
        action="store_true",
        help="copy stopped runs to results/in_progress/ and the final checkpoints of continued"
        " and keep_final runs to results/campaign/<run>/final/ (to commit), and exit",
    )
    p.add_argument("--runs-dir", type=Path, default=REPO / "runs")
    p.add_argument("--results-dir", type=Path, default=REPO / "results" / "campaign")
    p.add_argument("--tables-dir", type=Path, default=REPO / "docs" / "results")
    p.add_argument(
        "--parked-dir", type=Path, default=None, help="default: in_progress/ beside --results-dir"
    )
    p.add_argument(
        "--ray",
        action="store_true",
        help="run each run as a Ray Tune trial: a local Ray runtime, one trial at a time",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --ray: an existing Ray cluster (HOST:PORT or auto), concurrent trials",
    )
    a = p.parse_args(argv)
    old_handler = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        campaign = Campaign(
            load_campaign(a.config), a.runs_dir, a.results_dir, a.tables_dir, a.parked_dir
        )
        if a.list:
            for exp, spec, state in campaign.plan(a.only):
                source = "" if state == "done" else campaign.source(spec)
                if state == "wait":
                    source = f"for {spec.waits_for.name}"  # type: ignore[union-attr]
                print(f"{exp.name:>14}  {spec.name:<40} {state}{f' ({source})' if source else ''}")
            sys.stdout.flush()  # a closed pipe raises here, inside the handler below
            return 0
        if a.park:
            for path in campaign.park_stopped(a.only):
                print(f"[campaign] parked {path}")
            return 0
        if a.re_evaluate:
            for name in campaign.re_evaluate(a.only):
                print(f"[campaign] re-evaluated {name}")
        elif not a.tables and (a.ray or a.address):
            from training.experiments.campaign.ray_driver import run_on_ray

            run_on_ray(campaign, a.config, a.only, a.max_runs, a.stop_after_minutes, a.address)
        elif not a.tables:
            campaign.run(a.only, a.max_runs, a.stop_after_minutes)
        for path in campaign.tables():
            print(f"[campaign] wrote {path}")
    except KeyboardInterrupt:
        print("[campaign] interrupted; the run in progress saved a checkpoint", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `--list | head`: the reader has all it wanted; say nothing
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except ConfigError as exc:  # the user's campaign file or flags: as argparse, status 2
        print(f"[campaign] error: {one_line(exc)}", file=sys.stderr)
        return 2
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"[campaign] error: {one_line(exc)}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, old_handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
