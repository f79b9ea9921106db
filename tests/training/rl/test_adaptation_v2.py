"""v2 training pieces: privileged critic inputs, the ground estimator, actor-only exports."""

import numpy as np
import pytest
import torch

from rl2_controller import observation as obs_lib
from rl2_controller.checkpoint import policy_metadata
from rl2_controller.export import export_policy
from rl2_controller.networks import default_model, make_actor_critic
from rl2_controller.policy import DeployedPolicy
from training.rl.ppo import PPO, PPOConfig
from training.rl.storage import RolloutStorage
from training.task.locomotion_env import EnvConfig, LocomotionEnv

K = len(obs_lib.ESTIMATOR_OUTPUTS)


def test_privileged_observation_holds_the_simulator_truths_in_layout_order():
    env = LocomotionEnv(EnvConfig(friction="RR"), num_envs=3, seed=1)
    env.reset()
    for _ in range(5):
        env.step(np.zeros((3, 12)))
    p = env.privileged_observation()
    assert p.shape == (3, env.privileged_dim) == (3, obs_lib.PRIVILEGED_DIM)
    at = {n: slice(a, b) for n, a, b in obs_lib.privileged_layout()}
    np.testing.assert_allclose(p[:, at["friction_static"]][:, 0], env.friction.static, rtol=1e-6)
    np.testing.assert_allclose(p[:, at["friction_dynamic"]][:, 0], env.friction.dynamic, rtol=1e-6)
    w = env.world
    np.testing.assert_allclose(p[:, at["foot_normal_force"]], w.foot_contact_force_n, rtol=1e-5)
    np.testing.assert_allclose(p[:, at["base_height"]][:, 0], w.base_pos_w[:, 2], rtol=1e-6)
    np.testing.assert_allclose(p[:, at["base_lin_vel_true"]], w.base_lin_vel_b, atol=1e-6)
    targets = env.estimator_targets()
    np.testing.assert_allclose(targets[:, 0], env.friction.coefficient, rtol=1e-6)
    np.testing.assert_allclose(targets[:, 1:], w.base_lin_vel_b, atol=1e-6)


def test_no_lin_vel_env_gives_45_dim_observations():
    env = LocomotionEnv(EnvConfig(observation="no_lin_vel"), num_envs=2)
    assert env.reset().shape == (2, 45)
    with pytest.raises(ValueError, match="unknown observation variant"):
        EnvConfig(observation="blind45")


def test_asymmetric_critic_reads_privileged_inputs_and_refuses_to_run_without():
    cfg = default_model("ppo-rnn-concat", asymmetric_critic=True, estimator=True)
    m = make_actor_critic(48, 12, cfg, num_envs=4, privileged_dim=24, estimator_dim=K)
    obs, priv = torch.randn(4, 48), torch.randn(4, 24)
    _, v1 = m.step(obs, priv)
    m.reset()
    _, v2 = m.step(obs, priv + 1.0)
    assert not torch.allclose(v1, v2)  # the value depends on the privileged vector
    m.reset()
    with pytest.raises(ValueError, match="privileged"):
        m.step(obs)
    mean, est = m.act_inference(obs)  # the actor alone needs no privileged input
    assert mean.shape == (4, 12) and est.shape == (4, K)


@pytest.mark.parametrize("algo", ["ppo", "ppo-rnn-concat"])
def test_exported_actor_runs_on_the_blind_observation_only(tmp_path, algo):
    cfg = default_model(algo, asymmetric_critic=True, estimator=True)
    m = make_actor_critic(45, 12, cfg, privileged_dim=24, estimator_dim=K)
    meta = policy_metadata(cfg, 45, 12, "RR", "learned", observation="no_lin_vel")
    d = export_policy(m, meta, tmp_path / "p")
    module = torch.jit.load(str(d / "policy.pt"))
    names = {k.split(".")[0] for k in module.state_dict()}
    assert "critic" not in names and "privileged_normalizer" not in names
    h = torch.zeros(m.hidden_shape(1))
    action, _, estimate = module(torch.zeros(1, 45), h)
    assert action.shape == (1, 12) and estimate.shape == (1, K)
    policy = DeployedPolicy.load(d)
    policy.act(np.zeros(45))
    assert set(policy.ground_estimate) == set(obs_lib.ESTIMATOR_OUTPUTS)
    assert policy.metadata["observation"] == "no_lin_vel"
    with pytest.raises(ValueError, match="45 values"):
        policy.act(np.zeros(48))


def test_estimator_loss_falls_on_a_small_fixed_dataset():
    torch.manual_seed(0)
    T, N, D, P = 16, 32, 48, 24
    cfg = default_model("ppo", asymmetric_critic=True, estimator=True)
    model = make_actor_critic(D, 12, cfg, num_envs=N, privileged_dim=P, estimator_dim=K)
    storage = RolloutStorage(T, N, D, 12, None, privileged_dim=P, estimator_dim=K)
    alg = PPO(model, storage, PPOConfig(num_learning_epochs=1, num_mini_batches=1))
    obs = torch.randn(T, N, D)
    priv = torch.randn(T, N, P)
    targets = torch.cat([obs[..., :1].sigmoid(), obs[..., 1:4]], dim=-1)  # learnable from obs
    losses = []
    no = torch.zeros(N, dtype=torch.bool)
    for _ in range(40):
        with torch.inference_mode():  # as the runner's rollout
            for t in range(T):
                alg.act(obs[t], priv[t], targets[t])
                alg.process_env_step(torch.zeros(N), no, no)
            alg.compute_returns(obs[-1], priv[-1])
        losses.append(alg.update()["estimator_loss"])
    assert losses[-1] < 0.3 * losses[0]


def test_storage_requires_privileged_inputs_it_was_sized_for():
    storage = RolloutStorage(2, 3, 48, 12, None, privileged_dim=24)
    z = torch.zeros
    with pytest.raises(ValueError, match="privileged"):
        storage.add(z(3, 48), z(3, 12), z(3), z(3, 12), z(3, 12), z(3), z(3), z(3), z(3), None)
