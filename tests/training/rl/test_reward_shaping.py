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
