"""The numpy actor reproduces the TorchScript export, and the policy falls back when it cannot."""

import numpy as np
import pytest
import torch

from rl2_controller.checkpoint import policy_metadata
from rl2_controller.export import export_policy
from rl2_controller.networks import default_model, make_actor_critic
from rl2_controller.numpy_actor import NumpyActor
from rl2_controller.policy import (
    NUMPY_TOLERANCE,
    DeployedPolicy,
    PolicyLoadError,
    export_untrained_policy,
)


def _perturbed(tmp_path, algo):
    """An untrained export whose weights are shaken so every layer matters (normalizer too)."""
    d = export_untrained_policy(tmp_path / algo, algo)
    module = torch.jit.load(str(d / "policy.pt"))
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        for name, t in module.state_dict().items():
            if name.endswith("count") or not t.is_floating_point():
                continue
            t.add_(0.3 * torch.randn(t.shape, generator=gen))
            if name.endswith("var"):
                t.abs_().add_(0.1)
    extra = {"metadata.json": (d / "policy.json").read_text()}
    torch.jit.save(module, str(d / "policy.pt"), _extra_files=extra)
    return d


@pytest.mark.parametrize("algo", ["ppo", "ppo-rnn-hidden", "ppo-rnn-concat"])
def test_numpy_backend_matches_torchscript_over_a_carried_sequence(tmp_path, algo):
    d = _perturbed(tmp_path, algo)
    fast, ref = DeployedPolicy.load(d), DeployedPolicy.load(d, backend="torchscript")
    assert fast.backend == "numpy" and ref.backend == "torchscript"
    rng = np.random.default_rng(3)
    for _ in range(100):
        obs = rng.normal(0.0, 1.5, 48)
        assert np.abs(fast.act(obs) - ref.act(obs)).max() < NUMPY_TOLERANCE
    if algo != "ppo":
        assert np.abs(fast.hidden_state - ref.hidden_state).max() < NUMPY_TOLERANCE
        fast.reset()
        assert not fast.hidden_state.any()


def test_a_network_without_numpy_version_falls_back_or_fails_on_request(tmp_path):
    d = export_untrained_policy(tmp_path, "ppo-rnn-concat")
    meta = (d / "policy.json").read_text().replace('"activation": "elu"', '"activation": "gelu"')
    (d / "policy.json").write_text(meta)
    p = DeployedPolicy.load(d)
    assert p.backend == "torchscript" and "gelu" in p.backend_note
    assert p.act(np.zeros(48)).shape == (12,)
    with pytest.raises(PolicyLoadError, match="backend numpy"):
        DeployedPolicy.load(d, backend="numpy")


def test_unknown_backend_is_refused(tmp_path):
    with pytest.raises(ValueError, match="backend must be one of"):
        DeployedPolicy.load(export_untrained_policy(tmp_path), backend="tensorrt")


def test_numpy_actor_passes_the_sensor_height_scan_raw_like_the_export(tmp_path):
    torch.manual_seed(0)
    m = make_actor_critic(235, 12, default_model("ppo"))
    m.normalizer.update(torch.randn(300, 235) * 2.0 + 0.5)
    d = export_policy(m, policy_metadata(m.cfg, 235, 12, "1.0", "ideal_pd"), tmp_path / "s")
    module = torch.jit.load(str(d / "policy.pt"))
    actor = NumpyActor(module, {"algo": "ppo", "model_config": {}})
    h = np.zeros((1, 1))
    for obs in np.random.default_rng(0).normal(0.0, 1.0, (20, 235)):
        ref, _ = module(torch.from_numpy(obs).float().unsqueeze(0), torch.zeros(1, 1, 1))
        fast, _ = actor(obs, h)
        assert np.abs(fast - ref.squeeze(0).double().numpy()).max() < NUMPY_TOLERANCE


def test_compiled_actor_keeps_a_non_finite_observation_visible(tmp_path):
    """The kernel's fast-math must not turn NaN into numbers: the node's safe state needs it."""
    p = DeployedPolicy.load(_perturbed(tmp_path, "ppo-rnn-concat"), backend="numpy")
    obs = np.zeros(48)
    obs[5] = np.nan
    assert not np.all(np.isfinite(p.act(obs)))
