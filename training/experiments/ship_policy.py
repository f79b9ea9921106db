"""Copy a run's export into policies/<name>/ with its card, learning curve and evaluation.

The shipped directory is what the controller node and the slip test load: policy.pt
(TorchScript, normalizer baked in), policy.json (metadata), card.json (how it was made and how
well it does), training_curve.csv (a few columns of progress.csv) and training_curve.png.

    python training/experiments/ship_policy.py runs/ppo_rnn_concat_rr_s0 \
        policies/ppo_rnn_concat_rr --eval results/concat_rr \
        --command "python training/train.py ..."
    python training/experiments/ship_policy.py --reexport policies/*   # (re)write policy.onnx

policy.onnx (needs the [onnx] extra) is exported from the shipped policy.pt itself, so the two
files hold the same numbers; the re-export checks that with onnxruntime before it writes.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path

from rl2_controller.checkpoint import load_checkpoint
from rl2_controller.export import METADATA_FILE, ONNX_FILE, POLICY_FILE, export_onnx
from rl2_controller.policy import ONNX_TOLERANCE, DeployedPolicy, PolicyLoadError
from training import REPO
from training.rl.config import run_cli

CURVE_COLUMNS = (
    "iteration", "env_steps", "wall_s", "steps_per_s", "episode_return", "lin_vel_error_m_s",
    "fall_rate", "action_std", "penalty_scale",
)  # fmt: skip


def repo_relative(path: str | None) -> str | None:
    """`path` relative to the repository when inside it: a card names no machine's paths."""
    if not path:
        return None
    p = Path(path)
    return str(p.relative_to(REPO)) if p.is_absolute() and p.is_relative_to(REPO) else path


def check_inputs(run: Path, eval_dir: Path | None) -> None:
    """Every file `ship` reads, checked before it writes anything: no half-shipped directory."""
    needed = [run / "checkpoints" / "last.pt", run / "policy" / POLICY_FILE,
              run / "policy" / METADATA_FILE, run / "progress.csv"]  # fmt: skip
    if eval_dir is not None:
        needed += [eval_dir / "per_run.json", eval_dir / "table.md"]
    missing = [str(path) for path in needed if not path.is_file()]
    if missing:
        raise ValueError(
            f"cannot ship {run}: missing {', '.join(missing)} (RUN is a train.py output "
            "directory, --eval an evaluate.py output or docs/results/<experiment>)"
        )


def ship(run: Path, dest: Path, eval_dir: Path | None, command: str) -> Path:
    check_inputs(run, eval_dir)
    data = load_checkpoint(run / "checkpoints" / "last.pt")
    meta = data["metadata"]
    dest.mkdir(parents=True, exist_ok=True)
    for name in (POLICY_FILE, METADATA_FILE):
        shutil.copy2(run / "policy" / name, dest / name)
    DeployedPolicy.load(dest)  # the shipped copy must load
    reexport_onnx(dest)
    rows = list(csv.DictReader((run / "progress.csv").open()))
    with (dest / "training_curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CURVE_COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    if eval_dir is not None and (eval_dir / "learning_curves.png").exists():
        shutil.copy2(eval_dir / "learning_curves.png", dest / "training_curve.png")
    card = {
        "name": dest.name,
        "algo": meta["algo"],
        "train_friction": meta["train_friction"],
        "actuator": meta["actuator"],
        "gru": meta["gru"],
        "rl2_carry_hidden": meta["rl2_carry_hidden"],
        "command": command,
        "seed": meta.get("seed"),
        "iterations": meta.get("iteration"),
        "env_steps": meta.get("env_steps"),
        "wall_clock_s": meta.get("wall_clock_s"),
        "code_version": meta["code_version"],
        "machine": "2 shared CPU cores, no GPU",
        "final_training_stats": {k: rows[-1].get(k) for k in CURVE_COLUMNS},
        # a fine-tuned run's counters are its own; the samples of the run it started from add up
        "fine_tuned_from": repo_relative(data["train_config"]["runner"].get("init_from")),
    }
    if eval_dir is not None:
        eval_rows = json.loads((eval_dir / "per_run.json").read_text())
        # an experiment's table directory holds every run of it: keep this run's rows
        card["evaluation"] = [r for r in eval_rows if Path(r["run"]).name == run.name]
        if not card["evaluation"]:
            raise ValueError(f"{eval_dir / 'per_run.json'} has no rows of run {run.name}")
        card["evaluation_table_md"] = (eval_dir / "table.md").read_text()
    (dest / "card.json").write_text(json.dumps(card, indent=2) + "\n")
    return dest


def reexport_onnx(dest: Path) -> Path:
    """Write `dest`/policy.onnx from `dest`/policy.pt and check it against it with onnxruntime
    (the "onnx" backend's 32-step check); PolicyLoadError if it differs.
    """
    policy = DeployedPolicy.load(dest, backend="torchscript")
    path = export_onnx(policy.module, policy.metadata, dest / ONNX_FILE)
    checked = DeployedPolicy.load(dest, backend="onnx")  # raises if it differs by > tolerance
    if checked.backend != "onnx":
        raise PolicyLoadError(f"{path}: not within {ONNX_TOLERANCE} of {dest / POLICY_FILE}")
    return path


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run", type=Path, nargs="?")
    p.add_argument("dest", type=Path, nargs="?")
    p.add_argument(
        "--reexport", type=Path, nargs="+", default=[], metavar="POLICY_DIR",
        help="only (re)write policy.onnx of these shipped policy directories",
    )  # fmt: skip
    p.add_argument(
        "--eval", type=Path, default=None,
        help="output dir of training/evaluate.py or a campaign table dir (docs/results/<exp>)",
    )  # fmt: skip
    p.add_argument("--command", default="", help="the training command, for the card")
    a = p.parse_args(argv)
    if a.reexport:
        for dest in a.reexport:
            print(reexport_onnx(dest))
        return
    if a.run is None or a.dest is None:
        p.error("give RUN and DEST, or --reexport POLICY_DIR...")
    print(ship(a.run, a.dest, a.eval, a.command))


if __name__ == "__main__":
    run_cli(main, "ship_policy.py", errors=(ValueError,))
