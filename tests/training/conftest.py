"""A one-iteration PPO-RNN-Concat run (RR, 1 s episodes) shared by the evaluation-tool tests."""

from pathlib import Path

import pytest
import yaml


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    from training import train

    tmp = tmp_path_factory.mktemp("tiny_run")
    cfg = tmp / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({
        "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
        "env": {"nthread": 1, "episode_length_s": 1.0}, "model": {"seq_len": 8},
    }))  # fmt: skip
    train.main(["--algo", "ppo-rnn-concat", "--friction", "RR", "--config", str(cfg),
                "--iterations", "1", "--out", str(tmp / "run"), "--no-progress"])  # fmt: skip
    return tmp / "run"
