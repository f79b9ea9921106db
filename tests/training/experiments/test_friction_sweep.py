"""Constant-μ test grounds and the friction sweep built on them."""

import json

import numpy as np
import pytest

from training.evaluation.grounds import condition_env_config, constant_mu
from training.evaluation.rollout import evaluate_run
from training.experiments import friction_sweep as fs
from training.task.locomotion_env import LocomotionEnv


def test_a_constant_mu_ground_is_the_same_as_the_fi_condition_of_that_value(tiny_run):
    ckpt = tiny_run / "checkpoints" / "last.pt"
    a = evaluate_run(ckpt, "mu0.1", 3, seed=7)
    b = evaluate_run(ckpt, "0.1", 3, seed=7)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_a_mu_condition_sets_that_coefficient_and_bad_ones_are_refused():
    env = LocomotionEnv(condition_env_config({"nthread": 1}, "mu0.37"), 2)
    np.testing.assert_array_equal(env.friction.coefficient, [0.37, 0.37])
    assert constant_mu("RR") is None
    for bad in ("mu", "mux", "mu-0.1", "mu11", "munan"):
        with pytest.raises(ValueError, match="expected mu"):
            constant_mu(bad)


def test_half_return_mu_interpolates_the_first_crossing():
    mus = np.array([0.0, 0.1, 0.2])
    assert fs.half_return_mu(mus, np.array([0.0, 10.0, 20.0])) == pytest.approx(0.1)
    assert fs.half_return_mu(mus, np.array([0.0, 4.0, 20.0])) == pytest.approx(0.1375)
    assert fs.half_return_mu(mus[::-1], np.array([20.0, 4.0, 0.0])) == pytest.approx(0.1375)
    assert fs.half_return_mu(mus, np.array([0.0, 40.0, 20.0])) == pytest.approx(0.05)  # of best
    assert fs.half_return_mu(mus, np.array([-1.0, -2.0, -3.0])) is None


def test_the_sweep_resumes_from_its_cache_and_refuses_another_robot_count(
    tiny_run, tmp_path, monkeypatch
):
    calls = []

    def counting(*args, **kwargs):
        calls.append(args[1])
        return evaluate_run(*args, **kwargs)

    monkeypatch.setattr(fs, "evaluate_run", counting)
    cache = tmp_path / "per_episode.json"
    fs.sweep([tiny_run], [0.0, 0.5], 2, cache)
    first = json.loads(cache.read_text())
    results = fs.sweep([tiny_run], [0.0, 0.5, 1.0], 2, cache)
    assert calls == ["mu0", "mu0.5", "mu1"]  # the second call evaluated only μ = 1
    assert json.loads(cache.read_text())[:2] == first and len(results) == 3
    with pytest.raises(ValueError, match="robots, not 3"):
        fs.sweep([tiny_run], [0.0], 3, cache)

    md = fs.write_outputs(results, tmp_path / "out", 10_000)
    assert "| μ | PPO-Concat |" in md and "| 0.5 |" in md
    assert "| run | μ 0 | μ 0.5 | μ 1 | μ at half return |" in md
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 10_000


def test_the_plot_marks_the_thesis_returns_of_the_training_condition_at_its_fi_grounds():
    points = fs.thesis_points("RR")  # Table 4.6
    assert points["ppo"] == {0.0: -0.60, 0.1: 6.27, 0.5: 15.40, 1.0: 14.48}
    assert fs.thesis_points("1.0") == {}


def test_the_cli_rebuilds_from_its_cache_and_refuses_what_it_cannot_do(tiny_run, tmp_path, capsys):
    results = fs.main([str(tiny_run), "--mu", "0.2", "--envs", "2", "--out", str(tmp_path)])
    again = fs.main(["--tables", "--out", str(tmp_path)])
    assert len(again) == 1  # the cache keeps 4 decimals
    np.testing.assert_allclose(again[0]["return"], results[0]["return"], atol=5e-5)
    for argv in (["--tables", "--out", str(tmp_path / "none")], [str(tmp_path / "no_run")],
                 [str(tiny_run), "--mu", "-1"], []):  # fmt: skip
        with pytest.raises(SystemExit):
            fs.main(argv)
    assert "does not exist" in capsys.readouterr().err
