"""Data generation: excitation families, splits, segment-aware history features, config."""

import dataclasses

import numpy as np
import pytest

from actuator_net.config import GenerateConfig, load_config
from actuator_net.dataset import Episodes, history_features
from actuator_net.excitation import FAMILIES, HAA_TARGET_LIMIT_RAD, IS_HAA
from actuator_net.generate_data import generate_split
from actuator_net.sea import SeaParams


@pytest.mark.parametrize("name", list(FAMILIES))
def test_excitation_family_is_finite_seeded_and_inside_haa_range(name):
    make = FAMILIES[name].make_targets
    a = make(np.random.default_rng(5), 3, 200)
    assert a.shape == (200, 3, 12) and np.all(np.isfinite(a))
    assert np.all(np.abs(a[..., IS_HAA]) <= HAA_TARGET_LIMIT_RAD)
    np.testing.assert_array_equal(a, make(np.random.default_rng(5), 3, 200))
    assert not np.array_equal(a, make(np.random.default_rng(6), 3, 200))


def test_test_split_holds_motion_kinds_absent_from_training():
    cfg = dataclasses.replace(
        GenerateConfig(), episode_s=0.1, train_envs_per_family=1, test_envs_per_family=1, nthread=1
    )
    train = generate_split("train", cfg, seed=0, params=SeaParams())
    test = generate_split("test", cfg, seed=0, params=SeaParams())
    novel = set(test["family"]) - set(train["family"])
    assert novel and all(not FAMILIES[f].in_training for f in novel)
    assert train["tau_nm"].shape == (20, 4, 12) and np.all(np.abs(train["tau_nm"]) <= 80.0)
    np.testing.assert_array_equal(test["family"][:4], train["family"])  # same kinds first...
    assert not np.array_equal(train["target_rad"], test["target_rad"][:, :4])  # ...new episodes


def test_history_features_never_reach_before_a_segment_start():
    steps, envs = 8, 2
    q = np.zeros((steps, envs, 12), dtype=np.float32)
    target = np.arange(steps, dtype=np.float32)[:, None, None] * np.ones((1, envs, 12))
    start = np.zeros((steps, envs), dtype=bool)
    start[0] = True
    start[4, 1] = True
    ep = Episodes(target, q, q.copy(), q.copy(), start, np.array(["a", "b"]))
    x = history_features(ep, (0, 1, 3))
    np.testing.assert_array_equal(x[5, 0, 0, :3], [5, 4, 2])  # plain history
    np.testing.assert_array_equal(x[5, 1, 0, :3], [5, 4, 4])  # clamped to the reset at 4
    np.testing.assert_array_equal(x[1, 0, 0, :3], [1, 0, 0])  # clamped to the log start


def test_config_rejects_unknown_keys(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("train:\n  hiden: [8, 8]\n")
    with pytest.raises(ValueError, match="hiden"):
        load_config(path)
    assert load_config().train.hidden  # the shipped YAML parses
