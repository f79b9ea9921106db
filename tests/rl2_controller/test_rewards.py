"""Each reward term of thesis Table 3.2 on a case computed by hand, and the weighted sum."""

import numpy as np
import pytest

from rl2_controller import rewards as R


def _cmd(vx=0.0, vy=0.0, wz=0.0):
    return np.array([[vx, vy, wz]])


def test_linear_velocity_tracking_is_exp_of_the_squared_xy_error_over_std_squared():
    # error (1.0 - 0.5, 0.0 - 0.5) -> 0.25 + 0.25 = 0.5; exp(-0.5 / 0.25) = exp(-2)
    got = R.track_lin_vel_xy_exp(_cmd(1.0, 0.0), np.array([[0.5, 0.5, 9.0]]))
    np.testing.assert_allclose(got, [np.exp(-2.0)])
    assert R.track_lin_vel_xy_exp(_cmd(1.0), np.array([[1.0, 0.0, 3.0]]))[0] == 1.0  # z ignored


def test_yaw_rate_tracking_is_exp_of_the_squared_z_error_over_std_squared():
    # error 1.0 - 0.5 = 0.5 -> 0.25; exp(-0.25 / 0.25) = exp(-1); roll/pitch rates ignored
    got = R.track_ang_vel_z_exp(_cmd(wz=1.0), np.array([[7.0, -7.0, 0.5]]))
    np.testing.assert_allclose(got, [np.exp(-1.0)])


def test_vertical_velocity_and_roll_pitch_rate_penalties_are_squares():
    assert R.lin_vel_z_l2(np.array([[5.0, 5.0, -2.0]]))[0] == 4.0
    assert R.ang_vel_xy_l2(np.array([[1.0, -2.0, 9.0]]))[0] == 5.0


def test_torque_acceleration_and_action_rate_penalties_are_sums_of_squares():
    tau = np.zeros((1, 12))
    tau[0, :3] = [1.0, 2.0, -3.0]
    assert R.dof_torques_l2(tau)[0] == 14.0
    assert R.dof_acc_l2(2.0 * tau)[0] == 56.0
    assert R.action_rate_l2(tau, np.zeros((1, 12)))[0] == 14.0
    assert R.action_rate_l2(tau, tau)[0] == 0.0


def test_feet_air_time_pays_air_time_beyond_half_a_second_at_touchdown_only_when_commanded():
    first = np.array([[True, False, True, False]])
    air = np.array([[0.7, 0.9, 0.3, 0.0]])  # the untouched feet's air times do not count
    # (0.7 - 0.5) + (0.3 - 0.5) = 0.0; with 0.8 instead of 0.3: 0.2 + 0.3 = 0.5
    assert R.feet_air_time(first, air, _cmd(1.0))[0] == pytest.approx(0.0)
    air[0, 2] = 0.8
    assert R.feet_air_time(first, air, _cmd(0.0, 1.0))[0] == pytest.approx(0.5)
    assert R.feet_air_time(first, air, _cmd(0.05, 0.05))[0] == 0.0  # |v*| <= 0.1 m/s


def test_undesired_contacts_count_the_thighs_touching():
    got = R.undesired_contacts(np.array([[True, False, True, True]]))
    assert got.dtype == np.float64 and got[0] == 3.0


def test_air_timer_reports_the_flight_time_at_the_first_contact_and_resets():
    dt = 0.02
    timer = R.FeetAirTime(num_envs=2)
    up = np.zeros((2, 4), dtype=bool)
    down = np.ones((2, 4), dtype=bool)
    timer.update(down, dt)  # standing: no first contact, nothing in the air
    for _ in range(3):
        first, _ = timer.update(up, dt)
        assert not first.any()
    first, last_air = timer.update(down, dt)  # 3 steps up, landing on the 4th: 4 dt
    assert first.all()
    np.testing.assert_allclose(last_air, 4 * dt)
    timer.reset(np.array([1]))
    assert timer.air_time_s[1].sum() == 0.0 and timer.last_air_time_s[1].sum() == 0.0
    np.testing.assert_allclose(timer.last_air_time_s[0], 4 * dt)


def test_reward_terms_are_weight_times_value_times_dt():
    w = R.RewardWeights()
    n = 1
    terms = R.reward_terms(
        w, _cmd(1.0), np.array([[1.0, 0.0, 0.5]]), np.array([[0.0, 0.0, 0.0]]),
        np.ones((n, 12)), np.zeros((n, 12)), np.zeros((n, 12)), np.zeros((n, 12)),
        np.zeros((n, 4), dtype=bool), np.zeros((n, 4)), np.array([[True, False, False, False]]),
        dt_s=0.02,
    )  # fmt: skip
    assert set(terms) == set(w.as_dict())
    np.testing.assert_allclose(terms["track_lin_vel_xy_exp"], [1.0 * 1.0 * 0.02])
    np.testing.assert_allclose(terms["track_ang_vel_z_exp"], [0.5 * 1.0 * 0.02])
    np.testing.assert_allclose(terms["lin_vel_z_l2"], [-2.0 * 0.25 * 0.02])
    np.testing.assert_allclose(terms["dof_torques_l2"], [-1.0e-5 * 12.0 * 0.02])
    np.testing.assert_allclose(terms["undesired_contacts"], [-1.0 * 1.0 * 0.02])
    for name in ("ang_vel_xy_l2", "dof_acc_l2", "action_rate_l2", "feet_air_time"):
        assert terms[name][0] == 0.0


def _terms(weights, **gait):
    n = 2
    z = np.zeros((n, 12))
    return R.reward_terms(
        weights, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), z, z, z, z,
        np.zeros((n, 4), dtype=bool), np.zeros((n, 4)), np.zeros((n, 4), dtype=bool),
        dt_s=0.02, **gait,
    )  # fmt: skip


def test_gait_terms_are_off_and_absent_with_the_thesis_weights():
    terms = _terms(R.RewardWeights())
    assert not set(R.GAIT_TERMS) & set(terms)
    assert not set(R.GAIT_TERMS) & set(R.RewardWeights().as_dict())


def test_weighted_gait_terms_penalize_stance_slip_and_a_low_base():
    w = R.RewardWeights(feet_slide=-0.25, base_height_l2=-50.0)
    slip = np.array([[0.0, 0.0, 0.0, 0.0], [0.1, 0.2, 0.0, 0.3]])
    height = np.array([0.52, 0.40])
    terms = _terms(w, foot_contact_slip_m_s=slip, base_height_m=height)
    np.testing.assert_allclose(terms["feet_slide"], [0.0, -0.25 * 0.6 * 0.02])
    np.testing.assert_allclose(terms["base_height_l2"], [0.0, -50.0 * 0.12**2 * 0.02])


def test_grip_scaled_slip_is_free_on_ice_and_full_on_grippy_ground():
    w = R.RewardWeights(feet_slide_grip=-1.0)
    slip = np.array([[0.1, 0.2, 0.0, 0.3], [0.1, 0.2, 0.0, 0.3]])
    terms = _terms(w, foot_contact_slip_m_s=slip, ground_friction=np.array([0.0, 0.8]))
    np.testing.assert_allclose(terms["feet_slide_grip"], [0.0, -1.0 * 0.6 * 0.8 * 0.02])
    assert "feet_slide" not in terms


def test_grip_scaled_slip_without_the_ground_friction_is_an_error():
    with pytest.raises(ValueError, match="feet_slide_grip"):
        _terms(R.RewardWeights(feet_slide_grip=-1.0), foot_contact_slip_m_s=np.zeros((2, 4)))


def test_a_foot_held_in_the_air_past_the_limit_costs_and_a_swing_does_not():
    w = R.RewardWeights(feet_held_up=-1.0)
    air = np.array([[0.3, 0.0, 0.4, 0.0], [R.FOOT_HELD_UP_S + 0.02, 0.0, 0.3, 5.0]])
    terms = _terms(w, air_time_s=air)
    np.testing.assert_allclose(terms["feet_held_up"], [0.0, -1.0 * 2 * 0.02])


def test_stance_balance_is_zero_for_feet_used_alike_and_grows_for_a_held_leg():
    share = R.StanceShare(2)
    dt = 0.02
    for k in range(500):  # 10 s: a trot on robot 0, the same with LF always up on robot 1
        trot = np.array([k % 20 < 10, k % 20 >= 10, k % 20 >= 10, k % 20 < 10])
        held = trot.copy()
        held[0] = False
        share.update(np.stack([trot, held]), dt)
    value = R.feet_stance_balance(share.share)
    assert value[0] < 0.005  # pairs alike: only the ±0.05 ripple of the average (0.0025)
    np.testing.assert_allclose(value[1], np.var([0.0, 0.5, 0.5, 0.5]), atol=0.01)
    terms = _terms(R.RewardWeights(feet_stance_balance=-20.0), stance_share=share.share)
    np.testing.assert_allclose(terms["feet_stance_balance"], -20.0 * value * 0.02)
    share.reset(np.array([1]))
    assert np.all(share.share[1] == 1.0)  # a new episode starts standing


def test_a_weighted_gait_term_without_its_input_is_an_error():
    with pytest.raises(ValueError, match="feet_slide"):
        _terms(R.RewardWeights(feet_slide=-0.25), base_height_m=np.zeros(2))
