"""ONNX export and the "onnx" backend: explicit recurrent state, metadata, same numbers."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

pytest.importorskip("onnx", reason="the [onnx] extra (onnx, onnxruntime) is not installed")
ort = pytest.importorskip("onnxruntime", reason="the [onnx] extra is not installed")

from rl2_controller.export import ONNX_FILE, export_onnx, scripted_actor  # noqa: E402
from rl2_controller.networks import ActorCritic, default_model, make_actor_critic  # noqa: E402
from rl2_controller.policy import (  # noqa: E402
    DeployedPolicy,
    PolicyLoadError,
    export_untrained_policy,
    onnx_parity,
)

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p.parent for p in (ROOT / "policies").glob("*/policy.pt"))


def _session(path):
    return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])


def test_export_writes_policy_onnx_with_the_state_as_inputs_and_outputs(tmp_path):
    import onnx

    d = export_untrained_policy(tmp_path, "ppo-rnn-concat")
    s = _session(d / ONNX_FILE)
    assert [i.name for i in s.get_inputs()] == ["obs", "h_in"]
    assert [o.name for o in s.get_outputs()] == ["actions", "h_out"]
    props = {p.key: p.value for p in onnx.load(str(d / ONNX_FILE)).metadata_props}
    assert json.loads(props["policy.json"]) == json.loads((d / "policy.json").read_text())
    # batch is dynamic: 3 robots at once
    out = s.run(None, {"obs": np.zeros((3, 48), np.float32), "h_in": np.zeros((2, 3, 8), "f4")})
    assert out[0].shape == (3, 12) and out[1].shape == (2, 3, 8)


@pytest.mark.parametrize("algo", ["ppo", "ppo-rnn-hidden", "ppo-rnn-concat"])
def test_onnx_numpy_and_torchscript_backends_agree_over_32_steps(tmp_path, algo):
    d = export_untrained_policy(tmp_path, algo)
    policies = {b: DeployedPolicy.load(d, backend=b) for b in ("onnx", "numpy", "torchscript")}
    assert {b: p.backend for b, p in policies.items()} == {b: b for b in policies}
    rng = np.random.default_rng(1)
    for _ in range(32):
        obs = rng.normal(0.0, 2.0, 48)
        acts = {b: p.act(obs) for b, p in policies.items()}
        np.testing.assert_allclose(acts["onnx"], acts["torchscript"], atol=1e-5)
        np.testing.assert_allclose(acts["onnx"], acts["numpy"], atol=1e-5)
        if algo != "ppo":
            np.testing.assert_allclose(
                policies["onnx"].hidden_state, policies["torchscript"].hidden_state, atol=1e-5
            )
    policies["onnx"].reset()
    assert not policies["onnx"].hidden_state.any() if algo != "ppo" else True


@pytest.mark.parametrize("policy_dir", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_shipped_policy_has_an_onnx_export_with_the_same_numbers(policy_dir):
    import onnx

    assert (policy_dir / ONNX_FILE).is_file(), "run training/experiments/ship_policy.py --reexport"
    ts = DeployedPolicy.load(policy_dir, backend="torchscript")
    assert onnx_parity(_session(policy_dir / ONNX_FILE), ts.module, ts.metadata) <= 1e-5
    props = {p.key: p.value for p in onnx.load(str(policy_dir / ONNX_FILE)).metadata_props}
    assert json.loads(props["policy.json"]) == json.loads((policy_dir / "policy.json").read_text())


class _WithEstimator(nn.Module):
    """An actor with a ground-estimate head: forward -> (actions, h_new, estimate (B, K))."""

    def __init__(self, ac: ActorCritic, k: int) -> None:
        super().__init__()
        self.actor = scripted_actor(ac)
        self.head = nn.Linear(ac.obs_dim, k)

    def forward(self, obs: torch.Tensor, h: torch.Tensor):  # noqa: ANN201
        a, h_new = self.actor(obs, h)
        return a, h_new, self.head(obs)


@pytest.mark.parametrize("obs_dim", [48, 45])
def test_a_third_output_is_exported_as_ground_estimate_for_any_obs_size(tmp_path, obs_dim):
    torch.manual_seed(0)
    ac = make_actor_critic(obs_dim, 12, default_model("ppo-rnn-concat"))
    module = torch.jit.script(_WithEstimator(ac, 2).eval())
    meta = {"obs_dim": obs_dim, "gru": {"layers": 2, "hidden_size": 8, "seq_len": 128},
            "estimator": {"outputs": ["mu", "height"]}}  # fmt: skip
    path = export_onnx(module, meta, tmp_path / ONNX_FILE)
    s = _session(path)
    assert [o.name for o in s.get_outputs()] == ["actions", "h_out", "ground_estimate"]
    assert s.get_inputs()[0].shape[1] == obs_dim
    assert onnx_parity(s, module, meta) <= 1e-5


def test_the_onnx_backend_returns_the_ground_estimate(tmp_path):
    from rl2_controller.checkpoint import policy_metadata

    torch.manual_seed(0)
    cfg = default_model("ppo-rnn-concat")
    module = torch.jit.script(_WithEstimator(make_actor_critic(48, 12, cfg), 3).eval())
    meta = {**policy_metadata(cfg, 48, 12, "none", "none"), "estimator": {"outputs": list("abc")}}
    blob = json.dumps(meta)
    torch.jit.save(module, str(tmp_path / "policy.pt"), _extra_files={"metadata.json": blob})
    (tmp_path / "policy.json").write_text(blob)
    export_onnx(module, meta, tmp_path / ONNX_FILE)
    ox, ts = DeployedPolicy.load(tmp_path, "onnx"), DeployedPolicy.load(tmp_path, "torchscript")
    obs = np.random.default_rng(0).normal(size=48)
    np.testing.assert_allclose(ox.act(obs), ts.act(obs), atol=1e-5)
    assert list(ox.ground_estimate) == ["a", "b", "c"]
    np.testing.assert_allclose(
        list(ox.ground_estimate.values()), list(ts.ground_estimate.values()), atol=1e-5
    )


def test_onnx_backend_without_the_file_is_a_clear_load_error(tmp_path):
    d = export_untrained_policy(tmp_path, "ppo")
    (d / ONNX_FILE).unlink()
    with pytest.raises(PolicyLoadError, match="policy.onnx does not exist"):
        DeployedPolicy.load(d, backend="onnx")
