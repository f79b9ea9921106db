"""Learned actuator: weight file round trip, batched inference, per-env state, accuracy."""

import numpy as np
import pytest
import torch

from actuator_net.dataset import Episodes, history_features, ideal_pd_torque, torque_metrics
from actuator_net.excitation import air_chirp, ground_stance
from actuator_net.generate_data import rollout
from actuator_net.net import LearnedActuator, MlpNet, load_weights, save_weights
from actuator_net.rigs import FixedBaseRig, GroundRig
from actuator_net.sea import SeaActuator

TAPS = (0, 1, 3)


@pytest.fixture(params=[False, True], ids=["mlp", "mlp_linear_skip"])
def random_weights(request, tmp_path):
    torch.manual_seed(0)
    net = MlpNet(2 * len(TAPS), (8, 8), "tanh", linear_skip=request.param)
    net.input_mean.copy_(torch.randn(6) * 0.1)
    net.input_std.copy_(torch.rand(6) + 0.5)
    net.output_scale.copy_(torch.tensor(20.0))
    path = tmp_path / "w.npz"
    save_weights(path, net, TAPS, {"note": "test"})
    return net, path


def test_weight_file_round_trip_gives_identical_outputs(random_weights):
    net, path = random_weights
    loaded, taps, meta = load_weights(path)
    assert taps == TAPS and meta["note"] == "test"
    x = torch.randn(100, 6)
    with torch.no_grad():
        torch.testing.assert_close(loaded(x), net(x), rtol=0, atol=0)


def test_weight_file_with_pickled_objects_is_refused(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, w0=np.array([object()], dtype=object), meta_json=np.array("{}"))
    with pytest.raises(ValueError):
        load_weights(path)


def _random_episode(rng, steps=60, envs=3):
    segment_start = np.zeros((steps, envs), dtype=bool)
    segment_start[0] = True
    segment_start[25, 1] = True  # env 1 is reset mid-log
    return Episodes(
        *(rng.normal(0, 0.3, (steps, envs, 12)).astype(np.float32) for _ in range(4)),
        segment_start,
        np.array(["x"] * envs),
    )


def test_batched_inference_matches_offline_features_with_resets(random_weights):
    """Step-by-step inference (with a reset) equals the training-time feature pipeline."""
    net, path = random_weights
    ep = _random_episode(np.random.default_rng(1))
    act = LearnedActuator(3, path)
    online = []
    for k in range(ep.tau_nm.shape[0]):
        reset = np.nonzero(ep.segment_start[k])[0]
        if k and reset.size:
            act.reset(reset)
        online.append(
            act.torques(*(a[k].astype(np.float64) for a in (ep.target_rad, ep.q_rad, ep.qd_rad_s)))
        )
    x = torch.from_numpy(history_features(ep, TAPS).reshape(-1, 6))
    with torch.no_grad():
        offline = net(x).clamp(-80, 80).numpy().reshape(ep.tau_nm.shape)
    np.testing.assert_allclose(np.array(online), offline, atol=2e-4)


def test_reset_clears_history_of_given_envs_only(random_weights):
    _, path = random_weights
    rng = np.random.default_rng(2)
    act, ref = LearnedActuator(2, path), LearnedActuator(2, path)
    for k in range(10):
        inputs = [rng.normal(0, 0.3, (2, 12)) for _ in range(3)]
        if k == 6:
            act.reset(np.array([0]))
        tau, tau_ref = act.torques(*inputs), ref.torques(*inputs)
        np.testing.assert_array_equal(tau[1], tau_ref[1])
        if k == 6:
            fresh = LearnedActuator(1, path).torques(*(a[:1] for a in inputs))
            np.testing.assert_allclose(tau[0], fresh[0], atol=1e-5)  # float summation order
            assert np.abs(tau[0] - tau_ref[0]).max() > 1e-3


def test_torques_finite_and_bounded_for_extreme_finite_inputs():
    act = LearnedActuator(4)
    huge = np.full((4, 12), 1e300)
    for sign in (1.0, -1.0):
        tau = act.torques(sign * huge, -sign * huge, sign * huge)
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= 80.0)


@pytest.mark.parametrize("bad", ["nan", "inf", "shape", "num_envs"])
def test_bad_inputs_raise(bad):
    act = LearnedActuator(2)
    x = np.zeros((2, 12))
    args = {
        "nan": (x, np.full((2, 12), np.nan), x),
        "inf": (np.full((2, 12), np.inf), x, x),
        "shape": (x, x, np.zeros((2, 11))),
        "num_envs": (np.zeros((3, 12)),) * 3,
    }[bad]
    with pytest.raises(ValueError):
        act.torques(*args)


@pytest.mark.parametrize(
    "rig_cls, family", [(FixedBaseRig, air_chirp), (GroundRig, ground_stance)]
)
def test_shipped_net_tracks_ground_truth_on_fixed_trajectory(rig_cls, family):
    """Fixed seed, 2 s, 2 robots, the shipped weights closed-loop-free (teacher forced).

    Measured held-out test RMSE on these families: 0.19 N m (air_chirp) and 0.18 N m
    (ground_stance), docs/ACTUATOR.md. The tolerance is about twice that; the ideal PD on the
    same trajectories is 1.1-1.7 N m.
    """
    steps = 400
    targets = family(np.random.default_rng(123), 2, steps)
    log = rollout(rig_cls(2), SeaActuator(2), targets)
    ep = Episodes(**log, family=np.array(["x", "x"]))
    act = LearnedActuator(2)
    pred = np.array(
        [
            act.torques(
                *(log[k][i].astype(np.float64) for k in ("target_rad", "q_rad", "qd_rad_s"))
            )
            for i in range(steps)
        ]
    )
    net_rmse = torque_metrics(pred, ep.tau_nm)["rmse_nm"]
    pd_rmse = torque_metrics(ideal_pd_torque(ep), ep.tau_nm)["rmse_nm"]
    assert net_rmse < 0.45
    assert net_rmse < 0.4 * pd_rmse
