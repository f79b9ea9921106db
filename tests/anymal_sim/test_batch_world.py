import numpy as np
import pytest

from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld


@pytest.fixture(scope="module")
def standing_world():
    w = BatchWorld(2, nthread=1)
    w.set_pd_mode(constants.PD_KP_NM_PER_RAD, constants.PD_KD_NM_S_PER_RAD)
    w.set_ground_friction(np.arange(2), 1.0)
    targets = np.tile(constants.DEFAULT_JOINT_POS_RAD, (2, 1))
    for _ in range(100):  # 2 s
        w.step(targets, nstep=constants.DECIMATION)
    return w


def test_standing_robot_carries_its_weight_on_four_feet(standing_world):
    w = standing_world
    weight_n = 44.9652 * 9.81
    np.testing.assert_allclose(w.foot_contact_force_n.sum(axis=1), weight_n, rtol=0.03)
    assert np.all(w.foot_contact_force_n > 0.15 * weight_n)


def test_imu_reads_gravity_as_an_accelerometer_does(standing_world):
    acc = standing_world.imu_lin_acc_b
    np.testing.assert_allclose(acc[:, 2], 9.81, atol=0.2)
    np.testing.assert_allclose(standing_world.projected_gravity_b, [[0, 0, -1]] * 2, atol=0.02)


def test_standing_robot_has_no_slip_and_no_illegal_contact(standing_world):
    assert np.all(standing_world.foot_slip_vel_m_s < 0.01)
    assert not standing_world.illegal_contact.any()
    assert np.all((standing_world.base_height_m > 0.45) & (standing_world.base_height_m < 0.65))


def test_applied_torques_hold_the_pose_within_limits(standing_world):
    tau = standing_world.joint_torque_nm
    assert np.all(np.abs(tau) <= constants.TORQUE_LIMIT_NM + 1e-9)
    assert np.abs(tau).max() > 5.0  # the knees actually work against gravity


def test_base_velocity_is_reported_in_the_base_frame():
    w = BatchWorld(1, nthread=0)
    yaw = np.pi / 2
    w.reset(
        np.array([0]),
        base_pos=[[0, 0, 2.0]],
        base_quat_wxyz=[[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]],
        base_lin_vel_w=[[1.0, 0, 0]],
    )
    np.testing.assert_allclose(w.base_lin_vel_b[0], [0, -1.0, 0], atol=1e-9)


def test_a_dropped_robot_lands_on_its_base_when_limp_and_reports_it():
    w = BatchWorld(1, nthread=0)
    w.set_torque_mode()
    for _ in range(200):
        w.step(np.zeros((1, 12)), nstep=4)
    assert w.illegal_contact[0]


@pytest.mark.parametrize("ctrl", [np.zeros((3, 12)), np.zeros((2, 11)), np.full((2, 12), np.nan)])
def test_step_rejects_wrong_shapes_and_nan_torques(ctrl):
    w = BatchWorld(2, nthread=0)
    with pytest.raises(ValueError):
        w.step(ctrl)


def test_negative_or_nan_friction_is_rejected():
    w = BatchWorld(2, nthread=0)
    with pytest.raises(ValueError):
        w.set_ground_friction(np.arange(2), -0.1)
    with pytest.raises(ValueError):
        w.set_ground_friction(np.arange(2), np.nan)


def test_a_runaway_world_counts_as_diverged_before_mujoco_resets_it():
    """Finite but absurd speeds (no MuJoCo warning yet) must not reach the reward as values."""
    w = BatchWorld(2, nthread=1)
    w.set_pd_mode(constants.PD_KP_NM_PER_RAD, constants.PD_KD_NM_S_PER_RAD)
    w.reset(np.array([0, 1]), base_ang_vel_b=[[0.0, 0.0, 0.0], [0.0, 0.0, 5e3]])
    w.step(np.tile(constants.DEFAULT_JOINT_POS_RAD, (2, 1)))
    assert w.diverged().tolist() == [False, True]
    w.reset(np.array([1]))
    assert not w.diverged().any()
