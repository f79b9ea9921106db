"""The training reward: penalty curriculum, zero clip, a fall penalty that survives the clip."""

import numpy as np
import pytest

from training.rl.config import ConfigError
from training.rl.reward_shaping import training_reward
from training.rl.train_config import build_config, model_architecture

TERMS = {"track": np.array([0.02, 0.02, 0.02]), "slide": np.array([-0.01, -0.05, -0.05])}
FELL = np.array([False, False, True])


def test_penalties_are_scaled_then_clipped_at_zero():
    r = training_reward(TERMS, {"slide"}, 0.5, True, FELL)
    np.testing.assert_allclose(r, [0.015, 0.0, 0.0])
    unclipped = training_reward(TERMS, {"slide"}, 1.0, False, FELL)
    np.testing.assert_allclose(unclipped, [0.01, -0.03, -0.03])


def test_a_fall_costs_the_termination_penalty_even_where_the_clip_made_the_step_worth_zero():
    r = training_reward(TERMS, {"slide"}, 1.0, True, FELL, termination_penalty=-2.0)
    np.testing.assert_allclose(r, [0.01, 0.0, -2.0])  # alive-but-clipped 0 > fallen -2


def test_a_positive_termination_penalty_is_refused():
    with pytest.raises(ConfigError, match="termination_penalty"):
        build_config(model_architecture("ppo"), None, {"runner": {"termination_penalty": 1.0}})


@pytest.mark.parametrize(
    "runner", [{"clip_reward_at_zero": True}, {"termination_penalty": -1.0},
               {"clip_reward_at_zero": False, "penalty_scale_start": 0.5}],
)  # fmt: skip
def test_runner_shaping_with_the_envs_own_clip_is_refused(runner):
    """Two clips (the env's and the runner's) would hide which one shaped the reward."""
    overrides = {"runner": {"clip_reward_at_zero": False, **runner},
                 "env": {"only_positive_rewards": True}}  # fmt: skip
    with pytest.raises(ConfigError, match="only_positive_rewards"):
        build_config(model_architecture("ppo"), None, overrides)


def test_an_unshaped_runner_keeps_the_envs_reward():
    overrides = {"runner": {"clip_reward_at_zero": False, "penalty_scale_start": 1.0}}
    cfg = build_config(model_architecture("ppo"), None, overrides)
    assert not cfg.runner.shapes_reward
