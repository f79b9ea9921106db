"""The learned net and the ground-truth model run as the training env's actuator."""

import numpy as np
import pytest

from actuator_net.net import LearnedActuator
from actuator_net.sea import SeaActuator

locomotion_env = pytest.importorskip("training.task.locomotion_env")


@pytest.mark.parametrize("make", [LearnedActuator, SeaActuator], ids=["learned_net", "sea"])
def test_env_steps_with_actuator_model_and_resets_its_state(make):
    act = make(3)
    env = locomotion_env.LocomotionEnv(locomotion_env.EnvConfig(), 3, actuator=act)
    assert act.mujoco_pd_gains is None  # the env must call torques() at every substep
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(25):
        obs, reward, *_ = env.step(rng.normal(0, 0.3, (3, 12)))
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    assert np.all(np.abs(env.world.joint_torque_nm) <= 80.0 + 1e-6)
    assert np.all(env.world.base_height_m > 0.3)  # the robots are still standing
    env._reset_envs(np.array([1]))  # an env reset must reach the actuator
    assert act._fresh[1] and not act._fresh[0]
