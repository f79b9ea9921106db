"""The friction probe of the GRU state: its read-outs and its rollout bookkeeping."""

import json
from pathlib import Path

import numpy as np
import pytest

from anymal_sim import constants
from training.experiments import memory_probe as mp

ROOT = Path(__file__).resolve().parents[3]
CONCAT = ROOT / "policies" / "ppo_rnn_concat_rr"
PPO = ROOT / "policies" / "ppo_rr"


def test_ridge_probe_recovers_a_linear_signal_and_finds_nothing_in_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4000, 6)) * [1.0, 10.0, 0.1, 1.0, 1.0, 1.0]
    y = x @ np.array([0.2, 0.01, 1.0, 0.0, 0.0, 0.0]) + 0.5
    pred = mp.ridge_probe(x[:2000], y[:2000], x[2000:], l2=1e-6)
    assert mp.r_squared(y[2000:], pred) > 0.999
    noise = rng.normal(size=(4000, 6))
    pred = mp.ridge_probe(noise[:2000], y[:2000], noise[2000:])
    assert mp.r_squared(y[2000:], pred) < 0.02


def test_mlp_probe_reads_out_a_nonlinear_code_that_ridge_misses():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, size=(6000, 3))
    y = x[:, 0] ** 2  # symmetric: no linear read-out exists
    ridge = mp.r_squared(y[3000:], mp.ridge_probe(x[:3000], y[:3000], x[3000:]))
    mlp = mp.r_squared(y[3000:], mp.mlp_probe(x[:3000], y[:3000], x[3000:], iterations=1500))
    assert ridge < 0.05
    assert mlp > 0.9


def test_rollout_records_the_time_on_the_current_ground_and_resets_it_at_each_change():
    data = mp.rollout(CONCAT, num_envs=4, duration_s=1.2, stride=1, ri_interval_s=(0.2, 0.3))
    n = round(1.2 / constants.POLICY_DT_S)
    assert data["obs"].shape == (4, n, 48)
    assert data["gru"].shape == (4, n, 2 * 8)  # 2 layers x 8 units, layer-major
    mu, since = data["mu"], data["since_change_s"]
    assert np.all(since[:, 0] == 0.0)
    changed = mu[:, 1:] != mu[:, :-1]
    assert changed.sum() >= 4 * 3  # a new μ every 0.2–0.3 s
    assert np.all(since[:, 1:][changed] == 0.0)
    kept = ~changed & (since[:, 1:] > 0)
    np.testing.assert_allclose(since[:, 1:][kept], since[:, :-1][kept] + constants.POLICY_DT_S)
    assert np.all((mu >= 0.0) & (mu <= 1.0))


def test_observation_history_holds_every_second_past_observation_newest_first():
    data = mp.rollout(PPO, num_envs=2, duration_s=0.8, stride=1)
    obs, hist = data["obs"], data["history"]
    assert hist.shape == obs.shape[:2] + (mp.HISTORY_FRAMES * 48,)
    frames = hist.reshape(*obs.shape[:2], mp.HISTORY_FRAMES, 48)
    for j in range(mp.HISTORY_FRAMES):
        lag = j * mp.HISTORY_STRIDE
        np.testing.assert_array_equal(frames[:, lag:, j], obs[:, : obs.shape[1] - lag])
        np.testing.assert_array_equal(frames[:, :lag, j], np.repeat(obs[:, :1], lag, axis=1))


def test_probe_scores_every_feature_set_of_a_recurrent_policy_and_only_obs_for_the_mlp():
    concat = mp.probe(mp.rollout(CONCAT, 4, 0.4), mlp_iterations=5)
    assert set(concat["probes"]) == {f"{f}/{k}" for f in mp.FEATURE_SETS for k in ("ridge", "mlp")}
    ppo_data = mp.rollout(PPO, 4, 0.4)
    assert not ppo_data["recurrent"]
    assert set(mp.probe(ppo_data, mlp_iterations=5)["probes"]) == {
        f"{f}/{k}" for f in mp.MEMORYLESS_SETS for k in ("ridge", "mlp")
    }
    with pytest.raises(ValueError, match="has no GRU"):
        mp.features(ppo_data, "gru_state")
    md = mp.table([concat])
    assert "gru_state/mlp" in md and "mean μ (no probe)" in md


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"num_envs": 1}, "at least 2 robots"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"stride": 0}, "stride"),
    ],
)
def test_rollout_rejects_settings_that_leave_nothing_to_score(kwargs, match):
    args = {"num_envs": 4, "duration_s": 0.4, **kwargs}
    with pytest.raises(ValueError, match=match):
        mp.rollout(CONCAT, **args)


def test_policy_label_names_a_run_directory_by_its_run_not_by_policy():
    result = {"policy": "runs/ppo_rr_s1/policy", "algo": "ppo", "seed": 1}
    assert mp.policy_label(result) == "ppo s1 (ppo_rr_s1)"
    assert mp.policy_label({**result, "policy": "policies/ppo_rr"}) == "ppo s1 (ppo_rr)"


def test_probe_results_are_strict_json():
    result = mp.probe(mp.rollout(PPO, 4, 0.4), mlp_iterations=5)
    text = json.dumps(result, allow_nan=False)  # raises on inf/nan
    assert json.loads(text)["since_change_bins_s"][-1] == [5.0, None]
