"""ship_policy.py: a run's export becomes a policies/<name>/ directory with its card."""

import json

import yaml

from rl2_controller.policy import DeployedPolicy
from training import train
from training.experiments.ship_policy import ship

TINY = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1},
}


def test_a_shipped_fine_tune_names_the_run_it_started_from(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    args = ["--algo", "ppo", "--friction", "RR", "--config", str(cfg), "--no-progress"]
    train.main([*args, "--out", str(tmp_path / "base"), "--iterations", "1"])
    train.main([*args, "--out", str(tmp_path / "ft"), "--iterations", "1",
                "--init-from", str(tmp_path / "base")])  # fmt: skip
    shipped = tmp_path / "policies"
    base_dir = ship(tmp_path / "base", shipped / "base", None, "cmd a")
    ft_dir = ship(tmp_path / "ft", shipped / "ft", None, "cmd b")
    base = json.loads((base_dir / "card.json").read_text())
    ft = json.loads((ft_dir / "card.json").read_text())
    assert base["fine_tuned_from"] is None
    assert ft["fine_tuned_from"] == str(tmp_path / "base")
    assert ft["iterations"] == 1 and ft["command"] == "cmd b"  # its own counters
    assert DeployedPolicy.load(tmp_path / "policies" / "ft").metadata["algo"] == "ppo"


def test_a_card_names_a_path_inside_the_repository_relative_to_it():
    from training import REPO
    from training.experiments.ship_policy import repo_relative

    assert repo_relative(str(REPO / "results" / "x" / "last.pt")) == "results/x/last.pt"
    assert repo_relative("/elsewhere/last.pt") == "/elsewhere/last.pt"
    assert repo_relative(None) is None


def test_shipping_with_a_missing_evaluation_names_the_file_and_writes_nothing(tmp_path):
    import pytest

    run = tmp_path / "run"
    for rel in ("checkpoints/last.pt", "policy/policy.pt", "policy/policy.json", "progress.csv"):
        (run / rel).parent.mkdir(parents=True, exist_ok=True)
        (run / rel).write_text("")
    dest = tmp_path / "policies" / "p"
    with pytest.raises(ValueError, match="per_run.json"):
        ship(run, dest, tmp_path / "no_eval", "cmd")
    assert not dest.exists()


def test_a_checkpoint_without_an_export_is_exported_by_a_zero_iteration_resume(tmp_path):
    import shutil

    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    run = tmp_path / "run"
    train.main(["--algo", "ppo", "--friction", "RR", "--config", str(cfg), "--no-progress",
                "--out", str(run), "--iterations", "1"])  # fmt: skip
    shutil.rmtree(run / "policy")  # what a campaign keeps of a finished run: the checkpoint
    train.main(["--resume", str(run), "--iterations", "0", "--no-progress"])
    assert DeployedPolicy.load(run / "policy").metadata["iteration"] == 1
