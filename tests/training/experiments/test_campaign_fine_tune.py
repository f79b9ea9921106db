"""`fine_tunes:` in campaign.yaml: an experiment whose runs start from another's final models."""

import json
import shutil

import pytest
import yaml

from rl2_controller.checkpoint import load_checkpoint
from training.experiments.campaign.plan import load_campaign
from training.experiments.campaign.runs import Campaign
from training.rl.config import ConfigError

TINY_TRAIN = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1, "episode_length_s": 1.0},
}
PER_ITERATION = 4 * 16
GAIT = {**TINY_TRAIN, "env": {**TINY_TRAIN["env"], "reward_weights": {"base_height_l2": -10.0}}}


def _write(tmp_path, experiments):
    defaults = {"steps": 2 * PER_ITERATION, "max_minutes": 10.0, "eval_envs": 2, "test": ["1.0"],
                "config": TINY_TRAIN, "train": "RR", "algos": ["ppo"], "seeds": [0]}  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump({"defaults": defaults, "experiments": experiments}))
    return path


def test_a_fine_tuning_experiment_waits_then_starts_from_the_base_runs_final_model(tmp_path):
    path = _write(tmp_path, [
        {"name": "walk", "thesis_table": "4.6"},
        {"name": "gait", "thesis_table": "4.6", "fine_tunes": "walk", "run_tag": "gait",
         "steps": PER_ITERATION, "config": GAIT},
    ])  # fmt: skip
    c = Campaign(load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    assert [(s.name, state) for _, s, state in c.plan()] == [
        ("ppo_rr_s0", "start"),
        ("ppo_rr_gait_s0", "wait"),
    ]
    assert c.run(only=["gait"]) == []  # alone it waits: there is no model to start from yet
    assert c.run(only=["walk"]) == ["ppo_rr_s0"]
    final = tmp_path / "results" / "ppo_rr_s0" / "final" / "checkpoints" / "last.pt"
    assert final.is_file()  # kept because gait fine-tunes it
    shutil.rmtree(tmp_path / "runs")  # a fresh clone: only committed files
    assert c.run(only=["gait"]) == ["ppo_rr_gait_s0"]
    log = (tmp_path / "runs" / "ppo_rr_gait_s0.log").read_text()
    assert f"--init-from {final}" in log and "--resume" not in log
    summary = json.loads((tmp_path / "results" / "ppo_rr_gait_s0" / "summary.json").read_text())
    assert summary["iterations"] == 1 and summary["env_steps"] == PER_ITERATION  # its own budget
    assert summary["train_config"]["runner"]["init_from"] == str(final)
    assert summary["train_config"]["env"]["reward_weights"]["base_height_l2"] == -10.0
    # One update on top of the base's weights: moved (it learned), but by far less than the
    # distance between two random inits (it did not start from scratch).
    base = load_checkpoint(final)["model"]
    tuned = load_checkpoint(tmp_path / "runs" / "ppo_rr_gait_s0" / "checkpoints" / "last.pt")
    key = "trunk.0.weight"
    moved = (tuned["model"][key] - base[key]).norm().item()
    assert 0 < moved < 0.2 * base[key].norm().item()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"fine_tunes": "nothing"}, "no earlier experiment"),
        ({"run_tag": ""}, "needs a run_tag"),
        ({"seeds": [0, 1]}, r"no run of \(algo, seed\) \[\('ppo', 1\)\]"),
        ({"continues": "walk"}, "exclude each other"),
    ],
)
def test_bad_fine_tunes_are_refused_with_the_reason(tmp_path, change, message):
    ft = {"name": "gait", "thesis_table": "4.6", "fine_tunes": "walk", "run_tag": "gait", **change}
    path = _write(tmp_path, [{"name": "walk", "thesis_table": "4.6"}, ft])
    with pytest.raises(ConfigError, match=message):
        load_campaign(path)
