"""Every tensor of training is created on the training device, never on torch's default one.

A GPU run (`--device cuda`) breaks on the first tensor that lands on the CPU by default. This
machine has no GPU, so the same discipline is checked with the CPU as the training device and
torch's default device set to "meta" (tensors without data): a tensor created without an
explicit device is then a meta tensor, and the first operation that mixes it with the real
(CPU) ones raises. Two iterations of each architecture, and the export, run under it.
"""

import numpy as np
import pytest
import torch
import yaml

from rl2_controller.deployment import load_policy
from training import train


@pytest.fixture
def meta_default_device():
    torch.set_default_device("meta")
    try:
        yield
    finally:
        torch.set_default_device(None)


@pytest.mark.parametrize("algo", ["ppo", "ppo-rnn-concat"])
def test_training_creates_no_tensor_on_an_implicit_device(tmp_path, meta_default_device, algo):
    tiny = {
        "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
        "model": {"seq_len": 8, "asymmetric_critic": True, "estimator": True},
    }
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(tiny))
    out = tmp_path / "run"
    runner = train.main([
        "--algo", algo, "--friction", "RR", "--config", str(tmp_path / "tiny.yaml"),
        "--actuator", "ideal_pd", "--out", str(out), "--no-progress", "--iterations", "2",
    ])  # fmt: skip
    assert runner.iteration == 2
    assert all(p.device.type == "cpu" for p in runner.model.parameters())
    torch.set_default_device(None)
    policy = load_policy(str(out / "policy"))
    action = policy.act(runner.env.reset()[0])
    assert action.shape == (12,) and np.all(np.isfinite(action))


def test_cuda_training_without_a_cuda_torch_is_a_clear_error(tmp_path):
    if torch.cuda.is_available():
        pytest.skip("this torch sees a CUDA device")
    from training.rl.config import ConfigError
    from training.rl.runner import Runner
    from training.rl.train_config import build_config, model_architecture
    from training.task.locomotion_env import LocomotionEnv

    tiny = {"runner": {"num_envs": 2}, "env": {"backend": "warp", "device": "cuda"}}
    cfg = build_config(model_architecture("ppo"), None, tiny)
    env = LocomotionEnv(build_config(model_architecture("ppo"), None, {}).env, 2, seed=0)
    with pytest.raises(ConfigError, match="sees no CUDA device"):
        Runner(env, cfg, tmp_path / "run")
