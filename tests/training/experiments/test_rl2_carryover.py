"""Consecutive episodes per robot and the gain of the later ones over the first."""

import json

import numpy as np
import pytest

from training.evaluation.rollout import evaluate_run
from training.experiments import rl2_carryover as rc


def test_the_gain_is_the_later_episodes_mean_minus_the_first_per_robot():
    result = {
        "return": np.array([1.0, 5.0, 2.0, 3.0, 9.0, 6.0]),
        "robot": np.array([0, 1, 0, 1, 0, 1]),
        "episode_index": np.array([0, 0, 1, 1, 2, 2]),
    }
    # robot 0: (2 + 9) / 2 - 1 = 4.5; robot 1: (3 + 6) / 2 - 5 = -0.5
    assert rc.later_episode_gain(result) == pytest.approx(2.0)


def test_every_robot_reports_each_of_its_episodes_once(tiny_run):
    r = evaluate_run(tiny_run / "checkpoints" / "last.pt", "1.0", 3, 3, with_episode_index=True)
    pairs = sorted(zip(r["robot"].tolist(), r["episode_index"].tolist()))
    assert pairs == [(robot, k) for robot in range(3) for k in range(3)]
    assert r["return"].size == 9 and "robot" not in evaluate_run(
        tiny_run / "checkpoints" / "last.pt", "1.0", 2
    )


def test_results_are_cached_per_run_and_ground_and_tabulated(tiny_run, tmp_path):
    cache = tmp_path / "per_episode.json"
    rc.run_all([tiny_run], ["1.0"], 2, 2, cache, seed=3)
    items = rc.run_all([tiny_run], ["1.0", "RR"], 2, 2, cache, seed=3)
    assert [i["test"] for i in items] == ["1.0", "RR"]
    assert json.loads(cache.read_text()) == items
    with pytest.raises(ValueError, match="other --envs/--episodes"):
        rc.run_all([tiny_run], ["0.1"], 3, 2, cache, seed=3)
    md = rc.write_outputs(items, tmp_path / "out", 3)
    assert "| 1.0 | PPO-Concat | 1 |" in md and "gain of episodes 2–2 over 1" in md
    assert "K = 2 robots × 2 consecutive episodes" in md
