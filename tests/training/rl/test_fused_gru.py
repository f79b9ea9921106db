"""The update's compiled GRU equals nn.GRU (outputs and all gradients), with and without resets."""

import copy

import pytest
import torch
from torch import nn

from rl2_controller.networks import default_model, make_actor_critic
from training.rl.fused_gru import fused_gru
from training.rl.logger import OtherProcessesLoad
from training.rl.ppo import PPO, PPOConfig
from training.rl.storage import RolloutStorage


def _reference(gru, x, h0, starts):
    """nn.GRU step by step, zeroing the state at episode starts (t > 0)."""
    if starts is None:
        return gru(x, h0)[0]
    outs, h = [], h0
    for t in range(x.shape[0]):
        if t > 0:
            h = h * (1.0 - starts[t]).view(1, -1, 1)
        o, h = gru(x[t : t + 1], h)
        outs.append(o)
    return torch.cat(outs)


@pytest.mark.parametrize("layers,hidden", [(2, 8), (1, 48)])
@pytest.mark.parametrize("with_resets", [False, True])
def test_outputs_and_gradients_equal_nn_gru(layers, hidden, with_resets):
    torch.manual_seed(layers * 100 + hidden)
    gru = nn.GRU(48, hidden, layers)
    steps, batch = 32, 16
    x = torch.randn(steps, batch, 48, requires_grad=True)
    h0 = torch.randn(layers, batch, hidden, requires_grad=True)
    starts = (torch.rand(steps, batch) < 0.1).float() if with_resets else None
    weights = torch.randn(steps, batch, hidden)  # a loss that uses every output differently
    inputs = [x, h0, *gru.parameters()]

    ref = _reference(gru, x, h0, starts)
    ref_grads = torch.autograd.grad((ref * weights).sum(), inputs)
    out = fused_gru(gru, x, h0, starts)
    grads = torch.autograd.grad((out * weights).sum(), inputs)

    torch.testing.assert_close(out, ref, atol=2e-6, rtol=1e-5)
    for g, g_ref in zip(grads, ref_grads):
        torch.testing.assert_close(g, g_ref, atol=2e-5, rtol=1e-4)


def test_reset_cuts_the_gradient_into_earlier_steps():
    gru = nn.GRU(4, 3, 1)
    x = torch.randn(6, 1, 4, requires_grad=True)
    starts = torch.zeros(6, 1)
    starts[3] = 1.0
    out = fused_gru(gru, x, torch.zeros(1, 1, 3), starts)
    (grad,) = torch.autograd.grad(out[3:].sum(), x)
    assert torch.all(grad[:3] == 0.0) and torch.any(grad[3:] != 0.0)


def test_saturated_gates_give_finite_exact_limits():
    gru = nn.GRU(4, 3, 1)
    with torch.no_grad():
        gru.weight_ih_l0.fill_(100.0)  # pre-activations of +-400: exp overflows float32
    x = torch.cat([torch.ones(3, 2, 4), -torch.ones(3, 2, 4)])
    out = fused_gru(gru, x, torch.zeros(1, 2, 3))
    torch.testing.assert_close(out, gru(x, torch.zeros(1, 2, 3))[0])
    assert torch.isfinite(out).all()


def test_unsupported_gru_is_a_clear_error():
    with pytest.raises(ValueError, match="unidirectional"):
        fused_gru(nn.GRU(4, 3, batch_first=True), torch.randn(2, 5, 4), torch.zeros(1, 2, 3))
    with pytest.raises(TypeError, match="float32"):
        gru = nn.GRU(4, 3).double()
        fused_gru(gru, torch.randn(2, 5, 4, dtype=torch.float64), torch.zeros(1, 5, 3).double())


def _ppo(fused: bool, carry: bool) -> PPO:
    torch.manual_seed(0)
    cfg = default_model("ppo-rnn-concat", rl2_carry_hidden=carry, seq_len=8)
    model = make_actor_critic(48, 12, cfg, num_envs=4)
    storage = RolloutStorage(16, 4, 48, 12, (cfg.gru_layers, cfg.gru_hidden_size))
    cfg_ppo = PPOConfig(num_mini_batches=2, num_learning_epochs=2, fused_gru=fused)
    return PPO(model, storage, cfg_ppo)


@pytest.mark.parametrize("carry", [True, False])
def test_ppo_update_is_the_same_with_the_fused_gru(carry):
    algs = [_ppo(True, carry), _ppo(False, carry)]
    algs[1].model.load_state_dict(copy.deepcopy(algs[0].model.state_dict()))
    torch.manual_seed(1)
    rollout = [(torch.randn(4, 48), torch.rand(4), torch.rand(4) < 0.15) for _ in range(16)]
    losses = []
    for alg in algs:
        torch.manual_seed(2)
        with torch.inference_mode():
            for obs, rew, term in rollout:
                alg.act(obs)
                alg.process_env_step(rew, term, torch.zeros(4, dtype=torch.bool))
            alg.compute_returns(torch.randn(4, 48))
        torch.manual_seed(3)  # same mini-batch permutation
        losses.append(alg.update())
    for key in ("value_loss", "surrogate_loss", "kl"):
        assert losses[0][key] == pytest.approx(losses[1][key], rel=1e-4, abs=1e-7)
    for p_fused, p_ref in zip(algs[0].model.parameters(), algs[1].model.parameters()):
        torch.testing.assert_close(p_fused, p_ref, atol=1e-5, rtol=1e-4)


def test_other_processes_load_excludes_this_process(monkeypatch):
    samples = iter([(0.0, 10.0, 1.0), (2.0, 13.0, 2.5)])  # machine +3 CPU s, this process +1.5
    monkeypatch.setattr(OtherProcessesLoad, "_sample", staticmethod(lambda: next(samples)))
    load = OtherProcessesLoad()
    assert load.cores() == pytest.approx(0.75)  # (3 - 1.5) CPU s over 2 s of wall-clock


def test_other_processes_load_without_proc_is_none(monkeypatch):
    monkeypatch.setattr(OtherProcessesLoad, "_sample", staticmethod(lambda: None))
    assert OtherProcessesLoad().cores() is None
