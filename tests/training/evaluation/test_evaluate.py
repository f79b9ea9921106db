"""Thesis-style table: t-interval over seeds, bold best, '*' for equivalent, vs. PPO."""

import numpy as np
from scipy import stats

from training.evaluation.grounds import condition_env_config
from training.evaluation.plots import trailing_median
from training.evaluation.rollout import evaluate_run, flat_ground_scan
from training.evaluation.stats import ci95
from training.evaluation.tables import build_tables, results_from_json, results_to_json


def _res(algo, test, values):
    return [
        {"algo": algo, "train": "RR", "test": test, "return": np.array([v]),
         "lin_vel_error_m_s": np.array([0.1]), "fell": np.array([0.0])}
        for v in values
    ]  # fmt: skip


def test_ci95_uses_the_t_distribution():
    m, h = ci95(np.array([1.0, 2.0, 3.0]))
    assert m == 2.0 and abs(h - 4.302652729911275 * 1.0 / np.sqrt(3)) < 1e-9


def test_best_is_bold_equivalent_is_starred_and_vs_ppo_is_relative():
    results = (
        _res("ppo", "1.0", [10.0, 11.0, 12.0])
        + _res("ppo-rnn-concat", "1.0", [20.0, 21.0, 22.0])
        + _res("ppo-rnn-hidden", "1.0", [18.5, 21.0, 23.0])
    )
    md, rows = build_tables(results, "return")
    line = next(ln for ln in md.splitlines() if ln.startswith("| 1.0"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2].startswith("**21.00")  # Concat best
    assert cells[4].endswith("*")  # Hidden not significantly different
    assert not cells[1].endswith("*")  # PPO clearly worse
    p = stats.ttest_ind([20.0, 21.0, 22.0], [10.0, 11.0, 12.0], equal_var=False).pvalue
    assert cells[3] == f"+91 % (p {p:.2f})"  # Welch's p against PPO over the seeds
    assert abs(rows[0]["ppo-rnn-concat_vs_ppo_pct"] - 100 * (21 - 11) / 11) < 1e-9
    assert abs(rows[0]["ppo-rnn-concat_vs_ppo_p"] - p) < 1e-12


def test_identical_zero_falls_are_starred_and_get_no_nan_ratio():
    results = _res("ppo", "0.1", [1.0, 2.0]) + _res("ppo-rnn-concat", "0.1", [1.0, 2.0])
    md, _ = build_tables(results, "fell")
    line = next(ln for ln in md.splitlines() if ln.startswith("| 0.1"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1].startswith("**0.00") and cells[2] == "0.00 ± 0.00*"
    assert cells[3] == "0 % (p 1.00)" and "nan" not in md


def test_a_row_with_an_algorithm_on_one_seed_compares_episodes_for_every_algorithm():
    two_seeds = [
        {"algo": "ppo", "train": "mixed", "test": "boxes", "return": np.array(v),
         "lin_vel_error_m_s": np.array([0.1] * 3), "fell": np.zeros(3)}
        for v in ([1.0, 2.0, 3.0], [5.0, 6.0, 7.0])
    ]  # fmt: skip
    one_seed = [{**two_seeds[0], "algo": "ppo-sensor", "return": np.array([4.0, 4.0, 4.0])}]
    md, rows = build_tables(two_seeds + one_seed, "return")
    line = next(ln for ln in md.splitlines() if ln.startswith("| boxes"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert "†" in cells[1] and "†" in cells[2]  # both over episodes, not PPO over its 2 seeds
    assert "(p " not in md and "ppo-sensor_vs_ppo_p" not in rows[0]  # no p over one seed
    pooled = np.array([1.0, 2.0, 3.0, 5.0, 6.0, 7.0])
    assert rows[0]["ppo_n"] == 6
    assert abs(rows[0]["ppo_ci95"] - ci95(pooled)[1]) < 1e-9


def test_lower_is_better_for_tracking_error():
    results = _res("ppo", "RR", [1.0, 1.0]) + _res("ppo-rnn-concat", "RR", [1.0, 1.0])
    for r in results:
        r["lin_vel_error_m_s"] = np.array([0.5 if r["algo"] == "ppo" else 0.2])
    md, _ = build_tables(results, "lin_vel_error_m_s")
    assert "**0.20" in md


def test_terrain_tests_get_their_own_block_headed_terrain():
    results = _res("ppo", "RR", [1.0, 2.0]) + _res("ppo", "boxes", [3.0, 4.0])
    md, _ = build_tables(results, "return")
    assert "| FI | PPO |" in md and "| terrain | PPO |" in md
    assert md.index("| RR") < md.index("| boxes")


def test_terrain_condition_keeps_friction_and_spreads_robots_over_all_levels():
    cfg = condition_env_config({"friction": "1.0"}, "pyramid_slope")
    assert cfg.friction == "1.0" and cfg.terrain.kind == "pyramid_slope"
    assert not cfg.terrain.curriculum and cfg.terrain.max_init_level == cfg.terrain.num_levels - 1
    flat = condition_env_config({"friction": "RR"}, "0.1")
    assert flat.friction == "0.1" and flat.terrain is None


def test_unknown_test_condition_is_refused():
    import pytest

    with pytest.raises(ValueError, match="unknown test condition"):
        condition_env_config({}, "ice")


def test_per_episode_json_round_trip_rebuilds_the_same_table():
    results = _res("ppo", "RR", [1.0, 2.0, 4.0])
    again = results_from_json(results_to_json(results))
    assert build_tables(again, "return")[0] == build_tables(results, "return")[0]


def test_a_single_absurd_logged_value_does_not_flatten_the_learning_curve(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from training.evaluation.plots import _clip_outliers

    y = np.linspace(-5.0, 20.0, 200)
    y[50] = -7e8  # a diverged world's step in the episode log
    fig, ax = plt.subplots()
    ax.plot(np.arange(200), y)
    _clip_outliers(ax, [y])
    lo, hi = ax.get_ylim()
    assert -30 < lo < -5 and 20 < hi < 40
    assert any("outside the axis" in t.get_text() for t in ax.texts)
    plt.close(fig)


def test_learning_curves_are_smoothed_by_a_trailing_median_that_ignores_one_outlier():
    y = np.array([0.0, 1.0, 2.0, 1e9, 4.0, 5.0, 6.0])
    smoothed = trailing_median(y, 3)
    assert smoothed[0] == 0.0 and smoothed[1] == 0.5  # fewer values at the start
    assert smoothed.max() < 10  # the outlier never becomes a plotted point
    assert list(smoothed[-2:]) == [5.0, 5.0]
    assert trailing_median(y, 1) is y


def test_flat_ground_scan_keeps_proprioception_and_reads_the_ground_under_the_base():
    from terrain_manager.height_scan import height_scan
    from terrain_manager.terrain import TerrainConfig
    from training.task.locomotion_env import EnvConfig, LocomotionEnv, PushConfig

    terrain = TerrainConfig(kind="boxes", num_levels=2, max_init_level=1, tile_size_m=4.0)
    cfg = EnvConfig(terrain=terrain, height_scan=True, observation_noise=False,
                    push=PushConfig(enabled=False), nthread=1)  # fmt: skip
    env = LocomotionEnv(cfg, num_envs=3, seed=0)
    env.reset()
    for _ in range(5):
        obs = env.step(np.zeros((3, 12)))[0]
    w = env.world
    blind = flat_ground_scan(env, obs)
    np.testing.assert_array_equal(blind[:, :48], obs[:, :48])
    ground = env.terrain.height_at(w.base_pos_w[:, 0], w.base_pos_w[:, 1])
    expected = np.clip(w.base_pos_w[:, 2] - ground - 0.5, -1.0, 1.0)
    np.testing.assert_allclose(blind[:, 48:], np.repeat(expected[:, None], 187, 1), atol=1e-6)
    # The real scan sees the boxes, so the ablation removes something.
    real = height_scan(env.terrain, w.base_pos_w, np.zeros(3))
    assert np.ptp(real, axis=1).max() > 0.04


def test_flat_scan_is_refused_for_a_blind_policy(tmp_path):
    import pytest
    import yaml

    from training import train

    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({
        "runner": {"num_envs": 2, "num_steps_per_env": 8, "save_interval_minutes": 0.0},
        "env": {"nthread": 1, "episode_length_s": 1.0},
    }))  # fmt: skip
    train.main(["--algo", "ppo", "--friction", "1.0", "--config", str(cfg), "--iterations", "1",
                "--out", str(tmp_path / "run"), "--no-progress"])  # fmt: skip
    ckpt = tmp_path / "run" / "checkpoints" / "last.pt"
    with pytest.raises(ValueError, match="needs a policy trained with the height scan"):
        evaluate_run(ckpt, "1.0", 2, scan="flat")
    with pytest.raises(ValueError, match="scan must be one of"):
        evaluate_run(ckpt, "1.0", 2, scan="none")


def test_learning_curve_plot_draws_every_seed_and_a_ci_band_only_from_three_seeds(
    tmp_path, monkeypatch
):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.axes import Axes

    from training.evaluation.plots import plot_curves

    calls = {"plot": 0, "fill_between": 0}
    for name in calls:
        original = getattr(Axes, name)

        def counted(self, *args, _name=name, _original=original, **kwargs):
            calls[_name] += 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(Axes, name, counted)
    x = np.arange(50, dtype=float)

    def seeds(n):
        return [(x, x * (1 + 0.1 * s)) for s in range(n)]

    for n, lines, bands in ((1, 1, 0), (2, 3, 0), (3, 4, 1)):
        calls.update(plot=0, fill_between=0)
        plot_curves({"PPO": seeds(n)}, tmp_path / f"{n}.png")
        assert (calls["plot"], calls["fill_between"]) == (lines, bands), n
        assert (tmp_path / f"{n}.png").stat().st_size > 0


def test_an_export_acts_like_its_checkpoint_with_the_gru_carried(tiny_run):
    """The exported TorchScript (normalizer baked in) and the checkpoint's training module give
    the same actions for the same observations, step after step, with a partial GRU reset.
    """
    from training.evaluation.policy_source import load_policy

    ckpt, export = load_policy(tiny_run), load_policy(tiny_run / "policy")
    assert ckpt.checkpoint is not None and export.module is not None
    a, b = ckpt.actor(3), export.actor(3)
    rng = np.random.default_rng(0)
    for t in range(32):
        obs = rng.normal(0.0, 2.0, (3, 48)).astype(np.float32)
        np.testing.assert_allclose(a.act(obs), b.act(obs), atol=1e-5)
        np.testing.assert_allclose(a.hidden.numpy(), b.hidden.numpy(), atol=1e-5)
        if t == 10:
            ended = np.array([True, False, True])
            a.reset(ended)
            b.reset(ended)
            assert not b.hidden[:, 0].any() and b.hidden[:, 1].abs().sum() > 0


def test_evaluating_the_export_gives_the_returns_of_the_checkpoint(tiny_run):
    from dataclasses import replace

    from training.evaluation.policy_source import load_policy

    ckpt = load_policy(tiny_run / "checkpoints" / "last.pt")
    # an export has no training config; give it the run's (1 s episodes) to compare like for like
    export = replace(
        load_policy(tiny_run / "policy" / "policy.pt"), train_config=ckpt.train_config
    )
    a = evaluate_run(ckpt, "RR", 3, episodes_per_env=2)
    b = evaluate_run(export, "RR", 3, episodes_per_env=2)
    assert a["return"].size == 6
    np.testing.assert_allclose(a["return"], b["return"], rtol=1e-4, atol=1e-4)
    np.testing.assert_array_equal(a["fell"], b["fell"])
    assert a["three_legged"].shape == (6,) and set(a["three_legged"]) <= {0.0, 1.0}


def test_evaluate_cli_runs_a_shipped_policy_directory_and_a_lone_policy_pt(tmp_path):
    """A clone has policies/<name>/ (policy.pt + policy.json) and no checkpoint."""
    from rl2_controller.policy import export_untrained_policy
    from training import evaluate

    pol = export_untrained_policy(tmp_path / "pol")
    results = evaluate.main(
        [str(pol), str(pol / "policy.pt"), "--conditions", "1.0", "--envs", "2",
         "--out", str(tmp_path / "out")]
    )  # fmt: skip
    assert [r["run"] for r in results] == [str(pol), str(pol / "policy.pt")]
    assert all(r["return"].size == 2 and r["algo"] == "ppo-rnn-concat" for r in results)
    np.testing.assert_allclose(results[0]["return"], results[1]["return"])
    assert (tmp_path / "out" / "table.md").exists()


def test_load_policy_names_what_it_looked_for(tmp_path):
    import pytest

    from rl2_controller.checkpoint import CheckpointError
    from training.evaluation.policy_source import load_policy

    with pytest.raises(CheckpointError, match="policy.pt"):
        load_policy(tmp_path)


def test_a_gpu_trained_run_is_evaluated_on_the_cpu_path():
    trained = {"friction": "RR", "backend": "warp", "device": "cuda", "arrays": "torch"}
    cfg = condition_env_config(trained, "0.1")
    assert (cfg.backend, cfg.device, cfg.resolved_arrays) == ("mujoco", "cpu", "numpy")


def test_a_run_trained_with_extra_reward_terms_is_scored_with_the_thesis_reward():
    from rl2_controller import rewards as rew

    trained = {
        "friction": "RR",
        "observation": "no_lin_vel",
        "reward_weights": {"feet_slide": -0.25, "base_height_l2": -10.0},
        "base_height_target_m": 0.6,
    }
    cfg = condition_env_config(trained, "RR")
    assert cfg.reward_weights == rew.RewardWeights()
    assert cfg.base_height_target_m == rew.BASE_HEIGHT_TARGET_M
    assert cfg.observation == "no_lin_vel"  # what the policy sees is kept
