"""PPO pieces: GAE, storage windows, RL² carry-over in rollouts, one update step."""

import torch

from rl2_controller.networks import default_model, make_actor_critic
from training.rl.ppo import PPO, PPOConfig
from training.rl.storage import RolloutStorage

OBS, ACT = 48, 12


def _alg(algo="ppo-rnn-concat", carry=True, T=8, N=3, seq_len=4):
    cfg = default_model(algo, rl2_carry_hidden=carry, seq_len=seq_len)
    model = make_actor_critic(OBS, ACT, cfg, num_envs=N)
    hid = model.hidden_shape(N)
    storage = RolloutStorage(T, N, OBS, ACT, (hid[0], hid[2]) if model.is_recurrent else None)
    return PPO(model, storage, PPOConfig(num_mini_batches=2, num_learning_epochs=2)), model


def _rollout(alg, T, N, done_at=None):
    with torch.inference_mode():
        for t in range(T):
            alg.act(torch.randn(N, OBS))
            term = torch.zeros(N, dtype=torch.bool)
            if done_at is not None and t == done_at:
                term[0] = True
            alg.process_env_step(torch.rand(N), term, torch.zeros(N, dtype=torch.bool))
        alg.compute_returns(torch.randn(N, OBS))


def test_hidden_state_survives_episode_boundary_when_rl2_on():
    alg, model = _alg(carry=True)
    with torch.inference_mode():
        alg.act(torch.randn(3, OBS))
        alg.process_env_step(
            torch.zeros(3), torch.tensor([True, False, False]), torch.zeros(3, dtype=torch.bool)
        )
    assert model.get_hidden_state()[:, 0].abs().sum() > 0


def test_hidden_state_is_zeroed_at_episode_boundary_when_rl2_off():
    alg, model = _alg(carry=False)
    with torch.inference_mode():
        alg.act(torch.randn(3, OBS))
        alg.process_env_step(
            torch.zeros(3), torch.tensor([True, False, False]), torch.zeros(3, dtype=torch.bool)
        )
    h = model.get_hidden_state()
    assert torch.all(h[:, 0] == 0) and h[:, 1].abs().sum() > 0


def test_gae_matches_hand_computation():
    s = RolloutStorage(3, 1, OBS, ACT)
    s.rewards[:] = torch.tensor([[1.0], [0.0], [2.0]])
    s.values[:] = torch.tensor([[0.5], [0.2], [0.1]])
    s.dones[:] = torch.tensor([[0.0], [1.0], [0.0]])
    g, lam, last = 0.9, 0.8, torch.tensor([0.3])
    s.compute_returns(last, g, lam)
    d2 = 2.0 + g * 0.3 - 0.1
    d1 = 0.0 - 0.2  # episode ends after step 1: no bootstrap
    d0 = 1.0 + g * 0.2 - 0.5
    a = torch.tensor([d0 + g * lam * d1, d1, d2])
    torch.testing.assert_close(s.returns[:, 0], a + s.values[:, 0])


def test_recurrent_windows_carry_their_initial_states():
    alg, _ = _alg(T=8, N=3, seq_len=4)
    _rollout(alg, 8, 3)
    s = alg.storage
    batches = list(s.recurrent_mini_batch_generator(1, 1, 4, with_episode_starts=False))
    b = batches[0]
    assert b["obs"].shape == (4, 6, OBS) and b["hidden"].shape == (2, 6, 8)
    # find window 1 of env 2 (rollout steps 4..7) among the shuffled columns
    target = s.obs[4:8, 2]
    col = next(i for i in range(6) if torch.equal(b["obs"][:, i], target))
    torch.testing.assert_close(b["hidden"][:, col], s.hidden[4][:, 2])


def test_update_runs_and_changes_parameters():
    for algo, carry in (("ppo", True), ("ppo-rnn-concat", True), ("ppo-rnn-hidden", False)):
        alg, model = _alg(algo, carry)
        _rollout(alg, 8, 3, done_at=2)
        before = [p.clone() for p in model.parameters()]
        out = alg.update()
        assert all(torch.isfinite(torch.tensor(v)) for v in out.values())
        assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
