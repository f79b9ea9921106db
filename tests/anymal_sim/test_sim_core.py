"""The simulator's ROS-free core: friction parsing and schedule, safe torque, resets."""

import numpy as np
import pytest

from anymal_ros.input_validation import InputError
from anymal_sim import constants, lockstep
from anymal_sim.pd import pd_torque
from anymal_sim.sim_core import SimCore, parse_friction


def test_friction_messages_parse_with_or_without_an_effective_time():
    assert parse_friction([0.5, 0.4, 0.4]) == ((0.5, 0.4, 0.4), 0.0)
    assert parse_friction([0.5, 0.4, 0.4, 2.5]) == ((0.5, 0.4, 0.4), 2.5)
    for bad in ([0.5, 0.4], [np.nan, 0.4, 0.4], [-0.1, 0.4, 0.4], [11.0, 0.4, 0.4, 0.0]):
        with pytest.raises(InputError):
            parse_friction(bad)


def test_a_scheduled_friction_change_applies_from_its_step_only():
    core = SimCore(initial_friction=1.0)
    core.friction_queue.push(lockstep.POLICY_DT_NS, (0.3, 0.2, 0.2))
    assert not core.apply_due_friction() and core.friction == (1.0, 1.0, 1.0)
    for _ in range(constants.DECIMATION):
        core.physics_step(np.zeros(constants.NUM_JOINTS))
    assert core.apply_due_friction() and core.friction == (0.3, 0.2, 0.2)


def test_hold_is_the_pd_law_toward_the_default_pose_and_zero_is_zero():
    core = SimCore()
    w = core.world
    expected = pd_torque(constants.DEFAULT_JOINT_POS_RAD, w.joint_pos_rad[0], w.joint_vel_rad_s[0])
    np.testing.assert_array_equal(core.safe_torques("hold"), expected)
    assert not core.safe_torques("zero").any()


def test_a_requested_reset_is_reported_and_a_standing_robot_is_not_reset():
    core = SimCore()
    assert core.reset_if_needed(None, auto_reset_on_fall=True) is None
    assert core.reset_if_needed("service", auto_reset_on_fall=True) == "service"
