"""The actuator hot path: its compiled tanh, and equality with the torch net for any layout."""

import numpy as np
import pytest
import torch

from actuator_net import net_kernel
from actuator_net.net import LearnedActuator, MlpNet, save_weights
from actuator_net.net_kernel import TANH_P, TANH_Q, fit_rational_tanh


def _tanh_all(x):
    out = x.copy()
    net_kernel.tanh_inplace(out)
    return out


def test_rational_tanh_is_tanh_to_float32_precision_and_bounded():
    x = np.concatenate([np.linspace(-30, 30, 600_001), [0.0, 1e-8, -1e-8, 1e-30]])
    y = _tanh_all(x.astype(np.float32))
    np.testing.assert_allclose(y, np.tanh(x.astype(np.float32).astype(np.float64)), atol=4e-7)
    assert np.all(np.abs(y) <= 1.0)
    assert np.all(np.diff(y[:600_001]) >= -4e-7)  # monotone within the error bound


def test_tanh_constants_are_the_documented_fit():
    p, q = fit_rational_tanh(len(TANH_P) - 1, len(TANH_Q) - 1)
    np.testing.assert_allclose(p, TANH_P, rtol=1e-5)
    np.testing.assert_allclose(q, TANH_Q, rtol=1e-5)


@pytest.mark.parametrize(
    "hidden, activation, skip",
    [((16, 16), "tanh", False), ((32,), "softsign", True), ((8, 12, 6), "elu", False)],
)
def test_hot_path_equals_the_torch_net_over_a_history(tmp_path, hidden, activation, skip):
    """Any layer count, width, activation and the linear skip; 300 joints (a partial block)."""
    taps = (0, 2, 4)
    torch.manual_seed(0)
    net = MlpNet(2 * len(taps), hidden, activation, skip)
    with torch.no_grad():
        net.input_mean.copy_(torch.randn(6) * 0.1)
        net.input_std.copy_(torch.rand(6) + 0.5)
        net.output_scale.fill_(20.0)
    path = tmp_path / "w.npz"
    save_weights(path, net, taps, {})
    envs = 25
    act = LearnedActuator(envs, path, torque_limit_nm=1e6)
    rng = np.random.default_rng(0)
    history = []
    for _ in range(8):
        target, q, qd = rng.normal(0, 0.4, (3, envs, 12))
        tau = act.torques(target, q, qd)
        history.append(np.stack([target - q, qd]))
        feats = [history[max(len(history) - 1 - a, 0)] for a in taps]
        x = np.concatenate(
            [np.stack([f[0] for f in feats], -1), np.stack([f[1] for f in feats], -1)], -1
        )
        with torch.no_grad():
            ref = net(torch.from_numpy(x.reshape(-1, 6)).float()).numpy().reshape(envs, 12)
        np.testing.assert_allclose(tau, ref, rtol=1e-5, atol=2e-4)


def test_the_device_actuator_gives_the_host_actuators_torques_across_resets():
    """DeviceLearnedActuator (tensors, the device-resident env) = LearnedActuator (numpy)."""
    import torch

    from actuator_net.net import DeviceLearnedActuator, LearnedActuator

    host, device = LearnedActuator(4), DeviceLearnedActuator(4, "cpu")
    g = np.random.default_rng(0)
    for step in range(30):
        if step == 12:
            host.reset(np.array([1, 3]))
            device.reset(np.array([1, 3]))
        x = [g.normal(0, 0.3, (4, 12)) for _ in range(3)]
        expected = host.torques(*x)
        got = device.torques(*(torch.from_numpy(v) for v in x))
        assert isinstance(got, torch.Tensor) and got.shape == (4, 12)
        np.testing.assert_allclose(got.numpy(), expected, rtol=1e-5, atol=1e-4)
