"""Deployment API: export, load, act, RL² state handling, and clear errors for bad files."""

import json

import numpy as np
import pytest
import torch

from anymal_sim import constants
from rl2_controller.checkpoint import policy_metadata
from rl2_controller.export import export_policy
from rl2_controller.networks import default_model, make_actor_critic
from rl2_controller.policy import DeployedPolicy, PolicyLoadError, export_untrained_policy


@pytest.mark.parametrize("algo", ["ppo", "ppo-rnn-hidden", "ppo-rnn-concat"])
def test_untrained_export_loads_and_acts(tmp_path, algo):
    d = export_untrained_policy(tmp_path / algo, algo=algo)
    p = DeployedPolicy.load(d)
    a = p.act(np.zeros(48, np.float32))
    assert a.shape == (12,) and a.dtype == np.float64
    assert p.metadata["joint_names"] == list(constants.JOINT_NAMES)
    assert p.metadata["algo"] == algo
    if algo == "ppo":
        assert p.hidden_state is None and p.metadata["gru"] is None
    else:
        gru = p.metadata["gru"]
        assert p.hidden_state.shape == (gru["layers"] * gru["hidden_size"],)
    # the .pt file alone is self-describing too
    assert DeployedPolicy.load(d / "policy.pt").metadata["algo"] == algo


def test_hidden_state_is_kept_across_calls_until_reset(tmp_path):
    p = DeployedPolicy.load(export_untrained_policy(tmp_path, "ppo-rnn-concat"))
    obs = np.random.default_rng(0).normal(size=48).astype(np.float32)
    p.act(obs)
    h1 = p.hidden_state
    p.act(obs)
    assert np.any(h1 != 0) and np.any(p.hidden_state != h1)
    p.reset()
    assert np.all(p.hidden_state == 0)


def test_export_matches_the_training_network(tmp_path):
    """Checkpoint network (normalizer + mean head) and TorchScript export give the same actions."""
    torch.manual_seed(0)
    cfg = default_model("ppo-rnn-concat")
    m = make_actor_critic(48, 12, cfg, num_envs=1)
    m.normalizer.update(torch.randn(500, 48) * 3 + 1)
    meta = policy_metadata(cfg, 48, 12, "RR", "ideal_pd")
    p = DeployedPolicy.load(export_policy(m, meta, tmp_path))
    obs = torch.randn(20, 48) * 3 + 1
    with torch.no_grad():
        for o in obs:
            ref = m.step(m.normalizer(o.unsqueeze(0)))[0].squeeze(0).double().numpy()
            np.testing.assert_allclose(p.act(o.numpy()), ref, rtol=1e-5, atol=1e-6)


def test_missing_file_gives_clear_error(tmp_path):
    with pytest.raises(PolicyLoadError, match="does not exist"):
        DeployedPolicy.load(tmp_path / "nope")


def test_a_run_directory_instead_of_a_policy_says_what_to_pass(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "last.pt").write_bytes(b"")
    with pytest.raises(PolicyLoadError, match="--iterations 0"):  # a checkpoint only: export it
        DeployedPolicy.load(tmp_path)
    export_untrained_policy(tmp_path / "policy")
    with pytest.raises(PolicyLoadError, match="its exported policy is .*policy"):
        DeployedPolicy.load(tmp_path)


def test_corrupt_policy_file_gives_clear_error(tmp_path):
    d = export_untrained_policy(tmp_path)
    (d / "policy.pt").write_bytes(b"not a torchscript archive")
    with pytest.raises(PolicyLoadError, match="not a loadable TorchScript"):
        DeployedPolicy.load(d)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("joint_names", list(reversed(constants.JOINT_NAMES)), "joint order"),
        ("obs_dim", 235, "obs_dim"),
        ("format_version", 99, "format_version"),
    ],
)
def test_incompatible_metadata_is_rejected(tmp_path, key, value, match):
    d = export_untrained_policy(tmp_path)
    meta = json.loads((d / "policy.json").read_text())
    meta[key] = value
    (d / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(PolicyLoadError, match=match):
        DeployedPolicy.load(d)
