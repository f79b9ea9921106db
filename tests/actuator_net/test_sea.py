"""Ground-truth ANYdrive model: limits, delay, speed curve, per-env reset, hardware mode."""

import dataclasses

import numpy as np
import pytest

from actuator_net.rigs import GroundRig
from actuator_net.sea import SeaActuator, SeaParams, dc_motor_torque_limits
from anymal_sim import constants

DT = constants.PHYSICS_DT_S


def _hold(act: SeaActuator, target: float, steps: int, q: float = 0.0, qd: float = 0.0):
    """Torques of joint 0 over `steps` physics steps with the joint moving at constant qd."""
    n = act.num_envs
    out = []
    for k in range(steps):
        qk = np.full((n, 12), q + qd * k * DT)
        out.append(act.torques(np.full((n, 12), target + qd * k * DT), qk, np.full((n, 12), qd)))
    return np.array(out)[:, 0, 0]


def test_steady_state_torque_is_the_pd_law():
    act = SeaActuator(1)
    _hold(act, 0.0, 5)
    tau = _hold(act, 0.2, 60)
    assert tau[-1] == pytest.approx(constants.PD_KP_NM_PER_RAD * 0.2, abs=0.05)


def test_large_error_saturates_at_the_torque_limit():
    act = SeaActuator(1)
    _hold(act, 0.0, 2)
    tau = _hold(act, 3.0, 40)
    assert np.all(np.abs(tau) <= constants.TORQUE_LIMIT_NM + 1e-9)
    assert tau[-1] == pytest.approx(constants.TORQUE_LIMIT_NM, abs=0.5)


def test_dc_motor_curve_matches_isaaclab_formula():
    vel = np.array([0.0, 2.5, 5.0, 7.5, 10.0, -5.0])
    lo, hi = dc_motor_torque_limits(vel)
    np.testing.assert_allclose(hi, [80.0, 80.0, 40.0, 0.0, 0.0, 80.0])
    np.testing.assert_allclose(lo, [-80.0, -80.0, -80.0, -80.0, -80.0, -40.0])


def test_torque_falls_with_speed_on_the_motor_curve():
    """A joint moving at 5 rad/s with a huge error gets at most the curve's 40 N m, not 80."""
    act = SeaActuator(1)
    tau = _hold(act, 3.0, 80, qd=5.0)
    _, hi = dc_motor_torque_limits(np.array(5.0))
    assert tau[-1] <= float(hi) + 0.5
    assert tau[-1] > 0.5 * float(hi)


def test_command_delay_holds_the_old_target():
    delayed = SeaActuator(1, dataclasses.replace(SeaParams(), delay_s=0.01))  # 2 physics steps
    _hold(delayed, 0.0, 5)
    tau = _hold(delayed, 0.3, 4)
    assert np.abs(tau[:2]).max() < 1e-6  # the new target has not reached the drive yet
    assert tau[3] > 5.0
    # The default 4 ms delay: during the first 5 ms step the new target acts for only 1 ms.
    default, instant = SeaActuator(1), SeaActuator(1, dataclasses.replace(SeaParams(), delay_s=0))
    for act in (default, instant):
        _hold(act, 0.0, 5)
    assert _hold(default, 0.3, 1)[0] < 0.25 * _hold(instant, 0.3, 1)[0]


def test_reset_restarts_only_the_given_envs_in_steady_state():
    act, ref = SeaActuator(2), SeaActuator(2)
    rng = np.random.default_rng(0)
    for k in range(30):
        target, q, qd = (rng.normal(0, 0.3, (2, 12)) for _ in range(3))
        if k == 20:
            act.reset(np.array([1]))
        tau, tau_ref = act.torques(target, q, qd), ref.torques(target, q, qd)
        np.testing.assert_array_equal(tau[0], tau_ref[0])  # env 0 never notices env 1's reset
        if k == 20:
            steady = np.clip(80 * (target[1] - q[1]) - 2 * qd[1], -80, 80)
            fresh = SeaActuator(1).torques(target[1:], q[1:], qd[1:])[0]
            np.testing.assert_allclose(tau[1], fresh)
            np.testing.assert_allclose(tau[1], steady, atol=1.0)


@pytest.mark.parametrize("bad", ["nan", "shape", "num_envs"])
def test_bad_inputs_raise(bad):
    act = SeaActuator(2)
    x = np.zeros((2, 12))
    args = {
        "nan": (x, np.full((2, 12), np.nan), x),
        "shape": (x, x, np.zeros((2, 11))),
        "num_envs": (np.zeros((3, 12)),) * 3,
    }[bad]
    with pytest.raises(ValueError):
        act.torques(*args)


def test_hardware_mode_robot_stands_still():
    rig, act = GroundRig(2, nthread=1), SeaActuator(2)
    target = np.tile(constants.DEFAULT_JOINT_POS_RAD, (2, 1))
    taus = []
    for _ in range(400):  # 2 s
        tau = act.torques(target, rig.joint_pos_rad, rig.joint_vel_rad_s)
        rig.step(tau)
        taus.append(tau)
    assert not rig.fallen().any()
    assert np.all(rig.world.base_height_m > 0.4)
    late = np.array(taus[-100:])
    assert np.abs(np.diff(late, axis=0)).max() < 0.5  # settled: no chatter or limit cycle
