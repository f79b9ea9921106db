"""Network wiring and the RL² hidden-state interface."""

import pytest
import torch

from rl2_controller.networks import ModelConfig, default_model, make_actor_critic
from rl2_controller.normalizer import EmpiricalNormalizer
from rl2_controller.observation import PROPRIO_OBS_DIM, SENSOR_OBS_DIM

OBS, ACT = 48, 12


def test_thesis_gru_configs_are_the_defaults():
    hidden, concat = default_model("ppo-rnn-hidden"), default_model("ppo-rnn-concat")
    assert (hidden.gru_layers, hidden.gru_hidden_size, hidden.seq_len) == (1, 48, 64)
    assert (concat.gru_layers, concat.gru_hidden_size, concat.seq_len) == (2, 8, 128)
    assert default_model("ppo").mlp_dims == (256, 128)


def test_mlp_input_size_differs_between_hidden_and_concat():
    mlp = make_actor_critic(OBS, ACT, default_model("ppo"))
    hidden = make_actor_critic(OBS, ACT, default_model("ppo-rnn-hidden"))
    concat = make_actor_critic(OBS, ACT, default_model("ppo-rnn-concat"))
    assert mlp.trunk[0].in_features == OBS
    assert hidden.trunk[0].in_features == 48  # GRU output only
    assert concat.trunk[0].in_features == 8 + OBS  # [GRU output, observation]
    assert hidden.memory.num_layers == 1 and concat.memory.num_layers == 2
    assert not mlp.is_recurrent and hidden.is_recurrent and concat.is_recurrent


def test_gru_size_is_configurable():
    m = make_actor_critic(
        OBS, ACT, default_model("ppo-rnn-concat", gru_layers=3, gru_hidden_size=16)
    )
    assert m.get_hidden_state().shape == (3, 1, 16)
    assert m.trunk[0].in_features == 16 + OBS


def test_unknown_architecture_is_rejected():
    with pytest.raises(ValueError, match="architecture"):
        ModelConfig(architecture="ppo-lstm")


def test_reset_zeroes_only_done_envs():
    m = make_actor_critic(OBS, ACT, default_model("ppo-rnn-concat"), num_envs=4)
    m.step(torch.randn(4, OBS))
    m.reset(torch.tensor([True, False, True, False]))
    h = m.get_hidden_state()
    assert torch.all(h[:, [0, 2]] == 0) and torch.all(h[:, [1, 3]].abs().sum() > 0)


def test_sequence_forward_matches_step_by_step_rollout():
    """One GRU call over a window equals stepping the rollout (carry-over, no resets)."""
    torch.manual_seed(0)
    m = make_actor_critic(OBS, ACT, default_model("ppo-rnn-concat"), num_envs=3)
    obs = torch.randn(10, 3, OBS)
    h0 = m.get_hidden_state().clone()
    means = torch.stack([m.step(o)[0] for o in obs])
    seq_mean, _, _ = m.evaluate(obs, h0)
    torch.testing.assert_close(seq_mean, means)


def test_masked_sequence_forward_matches_rollout_with_resets():
    torch.manual_seed(0)
    m = make_actor_critic(OBS, ACT, default_model("ppo-rnn-hidden"), num_envs=2)
    obs = torch.randn(6, 2, OBS)
    starts = torch.zeros(6, 2)
    starts[3, 0] = 1.0  # env 0 begins a new episode at step 3
    h0 = m.get_hidden_state().clone()
    means = []
    for t in range(6):
        if t > 0:
            m.reset(starts[t].bool())
        means.append(m.step(obs[t])[0])
    seq_mean, _, _ = m.evaluate(obs, h0, starts)
    torch.testing.assert_close(seq_mean, torch.stack(means))


def test_normalizer_tracks_mean_and_std():
    torch.manual_seed(0)
    n = EmpiricalNormalizer(3)
    data = torch.randn(1000, 3) * torch.tensor([1.0, 2.0, 5.0]) + torch.tensor([0.0, 1.0, -3.0])
    for chunk in data.split(100):
        n.update(chunk)
    torch.testing.assert_close(n.mean, data.mean(0), atol=1e-4, rtol=0)
    torch.testing.assert_close(n.var, data.var(0, unbiased=False), atol=1e-3, rtol=1e-4)


def test_sensor_model_passes_the_height_scan_raw_and_normalizes_the_rest():
    torch.manual_seed(0)
    obs = torch.randn(500, SENSOR_OBS_DIM) * 3.0 + 1.0
    raw = make_actor_critic(SENSOR_OBS_DIM, 12, default_model("ppo"))
    raw.normalizer.update(obs)
    y = raw.normalizer(obs[:10])
    torch.testing.assert_close(y[:, PROPRIO_OBS_DIM:], obs[:10, PROPRIO_OBS_DIM:])
    assert y[:, :PROPRIO_OBS_DIM].abs().mean() < 0.9 * obs[:10, :PROPRIO_OBS_DIM].abs().mean()
    normalized = make_actor_critic(
        SENSOR_OBS_DIM, 12, default_model("ppo", normalize_height_scan=True)
    )
    normalized.normalizer.update(obs)
    assert not torch.allclose(normalized.normalizer(obs[:10])[:, PROPRIO_OBS_DIM:],
                              obs[:10, PROPRIO_OBS_DIM:])  # fmt: skip


def test_normalizer_rejects_a_raw_range_outside_its_size():
    with pytest.raises(ValueError, match="raw_from"):
        EmpiricalNormalizer(3, raw_from=4)
