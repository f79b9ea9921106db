import dataclasses

import numpy as np
import pytest

from anymal_sim import constants
from rl2_controller import rewards as rew
from training.task.locomotion_env import EnvConfig, LocomotionEnv, PushConfig
from training.task.velocity_commands import CommandConfig

TABLE_3_2 = {
    "track_lin_vel_xy_exp": 1.0,
    "track_ang_vel_z_exp": 0.5,
    "lin_vel_z_l2": -2.0,
    "ang_vel_xy_l2": -0.05,
    "dof_torques_l2": -1e-5,
    "dof_acc_l2": -2.5e-7,
    "action_rate_l2": -0.01,
    "feet_air_time": 0.125,
    "undesired_contacts": -1.0,
}

STILL = EnvConfig(
    reset_randomization=None,
    push=PushConfig(enabled=False),
    observation_noise=False,
    commands=CommandConfig(standing_probability=1.0),
    nthread=1,
)


def _stand(friction: str, seconds: float, num_envs: int = 2):
    env = LocomotionEnv(dataclasses.replace(STILL, friction=friction), num_envs=num_envs)
    env.reset()
    heights, done_any = [], False
    obs = None
    for _ in range(round(seconds / constants.POLICY_DT_S)):
        obs, reward, term, trunc, info = env.step(np.zeros((num_envs, 12)))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        done_any |= bool(term.any())
        heights.append(env.world.base_height_m.copy())
    return env, np.array(heights), done_any, obs


def test_default_pose_with_zero_actions_stands_for_20_s_at_fi_1():
    env, heights, fell, _ = _stand("1.0", 19.9)
    assert not fell
    assert heights.min() > 0.45 and heights.max() < 0.65
    assert env.diverged_count == 0


def test_standing_on_zero_friction_neither_crashes_nor_produces_nan():
    env, heights, _, obs = _stand("0.0", 5.0)
    assert np.all(np.isfinite(heights))
    assert env.diverged_count == 0


def test_reward_terms_are_table_3_2_scaled_by_dt():
    env = LocomotionEnv(STILL, num_envs=2)
    env.reset()
    for _ in range(50):
        _, reward, _, _, info = env.step(np.zeros((2, 12)))
    terms = info["reward_terms"]
    assert set(terms) == set(TABLE_3_2)
    assert env.cfg.reward_weights.as_dict() == TABLE_3_2
    # Zero command while standing still: both tracking kernels ~ exp(0) = 1, times weight x dt.
    np.testing.assert_allclose(
        terms["track_lin_vel_xy_exp"], 1.0 * constants.POLICY_DT_S, rtol=0.02
    )
    np.testing.assert_allclose(
        terms["track_ang_vel_z_exp"], 0.5 * constants.POLICY_DT_S, rtol=0.02
    )
    np.testing.assert_allclose(reward, sum(terms.values()))
    assert np.all(terms["dof_torques_l2"] < 0)


def test_time_out_after_20_s_is_a_truncation_not_a_termination():
    env = LocomotionEnv(STILL, num_envs=2)
    env.reset()
    env.episode_step[:] = env.max_episode_steps - 1
    obs, _, term, trunc, info = env.step(np.zeros((2, 12)))
    assert trunc.all() and not term.any()
    assert info["episode"]["length_steps"].tolist() == [env.max_episode_steps] * 2
    assert env.episode_step.tolist() == [0, 0]


def test_base_contact_terminates_and_resets_the_env():
    env = LocomotionEnv(STILL, num_envs=1)
    env.reset()
    env.world.set_torque_mode()  # limp robot: falls onto its base
    env.actuator.mujoco_pd_gains = None
    env.actuator.kp = env.actuator.kd = 0.0
    fell = False
    for _ in range(150):
        _, _, term, _, info = env.step(np.zeros((1, 12)))
        if term[0]:
            fell = bool(info["episode"]["fell"][0])
            break
    assert fell


@pytest.mark.slow
def test_ten_thousand_random_steps_in_64_envs_stay_finite():
    env = LocomotionEnv(EnvConfig(friction="RI", nthread=2), num_envs=64, seed=3)
    obs = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, (64, 12)))
        if not (np.isfinite(obs).all() and np.isfinite(reward).all()):
            pytest.fail("non-finite observation or reward")
    assert obs.shape == (64, 48)


@pytest.mark.parametrize(
    "action", [np.zeros((3, 12)), np.zeros((2, 13)), np.full((2, 12), np.nan), np.zeros(12)]
)
def test_bad_actions_raise_value_errors(action):
    env = LocomotionEnv(STILL, num_envs=2)
    env.reset()
    with pytest.raises(ValueError):
        env.step(action)


def test_unknown_friction_condition_is_rejected():
    with pytest.raises(ValueError, match="unknown friction condition"):
        LocomotionEnv(dataclasses.replace(STILL, friction="icy"), num_envs=1)


def test_observation_layout_is_48_dims_with_command_and_last_action():
    env = LocomotionEnv(STILL, num_envs=2)
    obs = env.reset()
    assert obs.shape == (2, 48) and obs.dtype == np.float32
    action = np.full((2, 12), 0.3)
    obs, *_ = env.step(action)
    np.testing.assert_allclose(obs[:, 9:12], env.commands.command, atol=1e-6)
    np.testing.assert_allclose(obs[:, 36:48], 0.3, atol=1e-6)


def test_a_runaway_env_scores_zero_and_is_reset_instead_of_logging_a_huge_penalty():
    env = LocomotionEnv(STILL, num_envs=2)
    env.reset()
    env.world.reset(np.array([1]), base_ang_vel_b=[[0.0, 0.0, 5e3]])
    _, reward, term, _, info = env.step(np.zeros((2, 12)))
    assert term.tolist() == [False, True]
    assert reward[1] == 0.0 and info["thesis_reward"][1] == 0.0
    assert np.all(np.abs(info["thesis_reward"]) < 1.0)
    assert all(np.all(np.abs(v) < 1.0) for v in info["reward_terms"].values())
    assert info["lin_vel_error_m_s"][1] == 0.0
    assert env.diverged_count == 1
    assert not env.world.diverged().any()  # reset for its next episode


def test_weighted_gait_terms_reach_the_step_reward_and_the_episode_log():
    cfg = dataclasses.replace(
        STILL, reward_weights=rew.RewardWeights(feet_slide=-0.25, base_height_l2=-50.0)
    )
    env = LocomotionEnv(cfg, num_envs=2)
    env.reset()
    for _ in range(10):
        _, reward, _, _, info = env.step(np.zeros((2, 12)))
    terms = info["reward_terms"]
    assert {"feet_slide", "base_height_l2"} <= set(terms) and set(env.episode_terms) == set(terms)
    height = env.base_height_above_ground_m()
    expected = -50.0 * (height - rew.BASE_HEIGHT_TARGET_M) ** 2 * constants.POLICY_DT_S
    np.testing.assert_allclose(terms["base_height_l2"], expected, rtol=1e-9)
    assert np.all(terms["base_height_l2"] < 0) and np.all(terms["feet_slide"] <= 0)
    np.testing.assert_allclose(reward, sum(terms.values()))


def test_the_grip_scaled_slip_term_is_the_slip_term_times_each_envs_ground_coefficient():
    weights = rew.RewardWeights(feet_slide=-0.25, feet_slide_grip=-0.25)
    env = LocomotionEnv(dataclasses.replace(STILL, friction="RR", reward_weights=weights), 4)
    env.reset()
    for _ in range(10):
        _, _, _, _, info = env.step(np.zeros((4, 12)))
    terms = info["reward_terms"]
    mu = env.friction.coefficient
    assert len(set(mu.round(6))) > 1  # RR: a different ground under each env
    assert np.all(terms["feet_slide"] < 0)  # settling feet slide, so the product is not 0 = 0
    np.testing.assert_allclose(terms["feet_slide_grip"], terms["feet_slide"] * mu, rtol=1e-9)


def test_a_foot_lifted_for_longer_than_the_limit_is_counted_by_the_held_up_term():
    env = LocomotionEnv(
        dataclasses.replace(STILL, reward_weights=rew.RewardWeights(feet_held_up=-1.0)), 2
    )
    env.reset()
    _, _, _, _, info = env.step(np.zeros((2, 12)))
    assert np.all(info["reward_terms"]["feet_held_up"] == 0.0)  # standing: four feet down
    env.feet.air_time_s[1, 0] = rew.FOOT_HELD_UP_S  # as if LF had been up for the limit
    env.world.reset(np.array([1]), base_pos=[[0.0, 0.0, 1.5]])  # all four feet in the air
    _, _, _, _, info = env.step(np.zeros((2, 12)))
    held = info["reward_terms"]["feet_held_up"] / (-1.0 * constants.POLICY_DT_S)
    np.testing.assert_allclose(held, [0.0, 1.0])


def test_an_episode_reports_the_share_of_its_steps_each_foot_was_down():
    env = LocomotionEnv(dataclasses.replace(STILL, episode_length_s=0.2), 2)
    env.reset()
    env.world.reset(np.array([1]), base_pos=[[0.0, 0.0, 1.5]])  # robot 1 drops from 1.5 m
    for _ in range(10):
        _, _, _, _, info = env.step(np.zeros((2, 12)))
    down = info["episode"]["foot_down_fraction"]
    # robot 0 drops ~4 cm from the spawn pose (~0.09 s) and then stands on all four feet
    np.testing.assert_allclose(down[0], 0.5)
    np.testing.assert_array_equal(down[1], 0.0)  # a 0.95 m fall lasts 0.44 s: never down
    assert np.all(env.episode_foot_down_steps == 0)  # counters start again with the episode
