"""The training env and train.py on the MuJoCo Warp backend (Warp's CPU device).

Skipped without the gpu extra (`bash setup.sh --gpu`, which the README's test command runs).
The first Warp step compiles its kernels (~1 min on 2 cores, cached in ~/.cache/warp).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("mujoco_warp", reason="the Warp backend needs the gpu extra: .[gpu]")

from rl2_controller.checkpoint import load_checkpoint  # noqa: E402
from rl2_controller.deployment import load_policy  # noqa: E402
from training import train  # noqa: E402
from training.task.env_config import EnvConfig  # noqa: E402
from training.task.locomotion_env import LocomotionEnv  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
# One 20 ms step from the same state: float32 (Warp) against float64 (C MuJoCo) physics.
OBS_TOL = 2e-3
REWARD_TOL = 2e-3


def _deterministic_env(backend: str) -> LocomotionEnv:
    cfg = EnvConfig(
        friction="0.5", observation_noise=False, reset_randomization=None, backend=backend,
        nthread=1,
    )  # fmt: skip
    return LocomotionEnv(cfg, num_envs=2, seed=3)


def test_env_on_warp_gives_the_cpu_env_observation_and_reward_terms_for_one_step():
    cpu, warp = _deterministic_env("mujoco"), _deterministic_env("warp")
    obs_cpu, obs_warp = cpu.reset(), warp.reset()
    assert obs_warp.shape == obs_cpu.shape == (2, 48) and obs_warp.dtype == obs_cpu.dtype
    np.testing.assert_allclose(obs_warp, obs_cpu, atol=1e-5)
    np.testing.assert_allclose(warp.commands.command, cpu.commands.command)  # same seed, rng
    action = np.random.default_rng(0).uniform(-0.5, 0.5, (2, 12))
    o_cpu, r_cpu, term_cpu, _, info_cpu = cpu.step(action)
    o_warp, r_warp, term_warp, _, info_warp = warp.step(action)
    print("max |obs cpu - warp|", np.abs(o_cpu - o_warp).max())
    np.testing.assert_allclose(o_warp, o_cpu, atol=OBS_TOL)
    assert set(info_warp["reward_terms"]) == set(info_cpu["reward_terms"])
    for name, value in info_cpu["reward_terms"].items():
        np.testing.assert_allclose(info_warp["reward_terms"][name], value, atol=REWARD_TOL)
    np.testing.assert_allclose(r_warp, r_cpu, atol=REWARD_TOL * len(info_cpu["reward_terms"]))
    assert not term_cpu.any() and not term_warp.any()
    np.testing.assert_allclose(warp.world.ground_friction(), cpu.world.ground_friction())


@pytest.mark.parametrize("arrays", ["numpy", "torch"])
def test_two_warp_iterations_write_a_policy_the_controller_loads(tmp_path, arrays):
    tiny = {
        "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
        "model": {"seq_len": 8},
    }
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(tiny))
    out = tmp_path / "warp_run"
    runner = train.main([
        "--algo", "ppo-rnn-concat", "--friction", "RR", "--config", str(tmp_path / "tiny.yaml"),
        "--backend", "warp", "--device", "cpu", "--actuator", "ideal_pd", "--arrays", arrays,
        "--out", str(out), "--no-progress", "--iterations", "2",
    ])  # fmt: skip
    assert type(runner.env.world).__name__ == "WarpWorld"
    data = load_checkpoint(out / "checkpoints" / "last.pt")
    assert data["counters"]["iteration"] == 2
    assert data["train_config"]["env"]["backend"] == "warp"
    assert data["train_config"]["env"]["arrays"] == arrays
    policy = load_policy(str(out / "policy"))  # what the controller node calls at start-up
    obs = np.asarray(runner.env.reset()[0])  # the node's input is a host vector either way
    action = policy.act(obs)
    assert action.shape == (12,) and np.all(np.isfinite(action))


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--backend", "mujoco", "--device", "cuda"], "runs on the CPU"),
        (["--backend", "warp", "--device", "tpu"], "cpu, cuda or cuda:N"),
    ],
)
def test_impossible_backend_and_device_are_one_line_errors(tmp_path, flags, message):
    proc = subprocess.run(
        [sys.executable, str(REPO / "training" / "train.py"), *flags, "--iterations", "0",
         "--out", str(tmp_path / "x"), "--no-progress"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_cuda_on_a_machine_without_one_is_a_one_line_error(tmp_path):
    import warp as wp

    wp.init()
    if wp.get_cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device")
    proc = subprocess.run(
        [sys.executable, str(REPO / "training" / "train.py"), "--device", "cuda",
         "--iterations", "0", "--out", str(tmp_path / "x"), "--no-progress"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "no CUDA device" in proc.stderr and "Traceback" not in proc.stderr
