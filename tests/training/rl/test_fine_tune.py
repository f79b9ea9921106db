"""train.py --init-from / runner.init_from: a fresh run that starts from another run's model."""

import pytest
import torch
import yaml

from rl2_controller.checkpoint import CheckpointError, load_checkpoint
from training import train
from training.rl.config import ConfigError

TINY = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1},
}


def _config(tmp_path, name, **sections):
    cfg = {k: dict(v) for k, v in TINY.items()}
    for key, value in sections.items():
        cfg[key] = {**cfg.get(key, {}), **value}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def _train(tmp_path, name, config, *extra, algo="ppo-rnn-concat"):
    return train.main([
        "--algo", algo, "--friction", "RR", "--config", config,
        "--out", str(tmp_path / name), "--no-progress", *extra,
    ])  # fmt: skip


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("base")
    _train(tmp, "base", _config(tmp, "base"), "--iterations", "2")
    return tmp / "base"


def test_a_fine_tune_starts_from_the_other_runs_weights_with_fresh_counters(base_run, tmp_path):
    """The new reward is this run's (a gait term the base did not have); the model is the
    base's, normalizer included; iteration, samples and the optimizer start at zero."""
    gait = _config(tmp_path, "gait", env={"reward_weights": {"base_height_l2": -10.0}})
    ft = _train(tmp_path, "ft", gait, "--init-from", str(base_run), "--iterations", "0")
    base = load_checkpoint(base_run / "checkpoints" / "last.pt")
    for key, value in base["model"].items():
        torch.testing.assert_close(ft.model.state_dict()[key], value, msg=key)
    assert ft.iteration == 0 and ft.env_steps == 0
    assert not ft.alg.optimizer.state  # no Adam moments carried over
    assert ft.cfg.env.reward_weights.as_dict()["base_height_l2"] == -10.0
    assert ft.cfg.runner.init_from == str(base_run)  # recorded in the run's train_config


def test_a_fine_tuned_run_learns_and_resumes_from_its_own_checkpoint(base_run, tmp_path):
    cfg = _config(tmp_path, "ft")
    ft = _train(tmp_path, "ft", cfg, "--init-from", str(base_run), "--iterations", "1")
    assert ft.iteration == 1
    again = train.main(["--resume", str(tmp_path / "ft"), "--iterations", "0", "--no-progress"])
    for key, value in ft.model.state_dict().items():
        torch.testing.assert_close(again.model.state_dict()[key], value, msg=key)
    assert again.iteration == 1


def test_fine_tuning_from_another_architecture_is_a_clear_error(base_run, tmp_path):
    with pytest.raises(CheckpointError, match="its algo is 'ppo-rnn-concat'"):
        _train(tmp_path, "ft", _config(tmp_path, "ppo"), "--init-from", str(base_run),
               "--iterations", "0", algo="ppo")  # fmt: skip


def test_fine_tuning_from_other_layer_sizes_is_a_clear_error(base_run, tmp_path):
    wider = _config(tmp_path, "wider", model={"mlp_dims": [64, 32]})
    with pytest.raises(CheckpointError, match="does not fit this run's"):
        _train(tmp_path, "ft", wider, "--init-from", str(base_run), "--iterations", "0")


def test_init_from_and_resume_together_are_refused(base_run):
    with pytest.raises(ConfigError, match="pick one"):
        train.main(["--resume", str(base_run), "--init-from", str(base_run), "--no-progress"])


def test_init_from_a_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        _train(tmp_path, "ft", _config(tmp_path, "c"), "--init-from", str(tmp_path / "nope.pt"),
               "--iterations", "0")  # fmt: skip
