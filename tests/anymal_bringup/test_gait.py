"""Gait metrics equal their analytic values; contact-point slip ignores a rolling foot."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from anymal_bringup.bag_data import BagData
from anymal_bringup.gait import (
    GaitSeries,
    debounce,
    format_gait,
    gait_summary,
    nominal_stance,
    replay,
    segment_metrics,
    walking_metrics,
)
from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld
from anymal_sim.world_readings import contact_point_slip_xy

DT = constants.PHYSICS_DT_S


def test_contact_point_slip_of_a_rolling_sphere_is_zero_analytically():
    r, w = 0.03, 10.0  # rolling along +x: spin about +y, centre speed w * r
    v_centre = np.array([w * r, 0.0, 0.0])
    assert np.allclose(contact_point_slip_xy(v_centre, np.array([0.0, w, 0.0]), r), 0)
    sliding = contact_point_slip_xy(v_centre, np.zeros(3), r)  # no spin: all of it is slip
    assert np.allclose(sliding, [w * r, 0.0])
    rolling_y = contact_point_slip_xy(np.array([0, -w * r, 0]), np.array([w, 0, 0]), r)
    assert np.allclose(rolling_y, 0)


def test_contact_point_slip_of_a_sphere_rolling_in_mujoco_is_zero():
    xml = """<mujoco><option timestep="0.002" cone="elliptic" noslip_iterations="2"/>
      <worldbody><geom type="plane" size="0 0 1" friction="1 0.005 0.0001"/>
      <body pos="0 0 0.03"><freejoint/><geom type="sphere" size="0.03" mass="1"/></body>
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qvel[0], d.qvel[4] = 0.5, 0.5 / 0.03  # rolling start: v = w r
    for _ in range(200):
        mujoco.mj_step(m, d)
    res = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, 1, res, 0)
    omega, v = res[0:3], res[3:6]
    assert np.linalg.norm(v[0:2]) > 0.3  # the centre moves ...
    assert np.linalg.norm(contact_point_slip_xy(v, omega, 0.03)) < 5e-3  # ... the contact not


def test_batch_world_contact_slip_is_zero_in_the_air_and_small_when_standing():
    world = BatchWorld(2, nthread=1)
    assert world.foot_contact_slip_vel_m_s.shape == (2, 4)
    assert np.all(world.foot_contact_slip_vel_m_s == 0)  # spawned above the ground
    world.set_pd_mode(constants.PD_KP_NM_PER_RAD, constants.PD_KD_NM_S_PER_RAD)
    for _ in range(300):
        world.step(np.tile(constants.DEFAULT_JOINT_POS_RAD, (2, 1)))
    assert world.foot_contact_force_n.min() > constants.CONTACT_FORCE_THRESHOLD_N
    assert np.all(world.foot_contact_slip_vel_m_s < 0.01)
    np.testing.assert_array_equal(world.foot_slip_vel_m_s.shape, (2, 4))  # unchanged reading


def test_debounce_merges_contact_chatter():
    raw = np.zeros((100, 4), dtype=bool)
    raw[10:50] = True
    raw[20:22] = False  # a 10 ms dropout during stance
    raw[70:72] = True  # a 10 ms blip during swing
    clean = debounce(raw, 6)
    expected = np.zeros((100, 4), dtype=bool)
    expected[10:50] = True
    np.testing.assert_array_equal(clean, expected)


def _synthetic_series(duration_s=4.0, freq_hz=2.0, duty=0.6, clearance_m=0.08, height_m=0.5):
    """A trot-like pattern with known duty factor, stride rate, clearance and pose."""
    t = np.arange(round(duration_s / DT)) * DT
    phase = (t * freq_hz) % 1.0
    offsets = np.array([0.0, 0.5, 0.5, 0.0])  # LF+RH, RF+LH
    ph = (phase[:, None] + offsets) % 1.0
    stance = ph < duty
    swing_phase = np.clip((ph - duty) / (1 - duty), 0, 1)
    foot_h = np.where(stance, 0.0, clearance_m * np.sin(np.pi * swing_phase))
    q = np.tile(constants.DEFAULT_JOINT_POS_RAD, (t.size, 1))
    q[:, constants.JOINT_NAMES.index("LF_KFE")] += 0.2 * np.sin(2 * np.pi * freq_hz * t)
    return GaitSeries(
        t_s=t, base_height_m=np.full(t.size, height_m), joint_pos_rad=q, foot_height_m=foot_h,
        stance=stance, centre_slip_m_s=np.full((t.size, 4), 0.1),
        contact_slip_m_s=np.full((t.size, 4), 0.05),
    )  # fmt: skip


def test_gait_metrics_of_a_synthetic_trot_equal_the_analytic_values():
    s = _synthetic_series()
    g = segment_metrics(s, 0.0, 4.0)
    assert g["base_height_m"] == pytest.approx(0.5)
    assert g["duty_factor"] == pytest.approx(0.6, abs=0.01)
    # 8 cycles per foot in 4 s; the first touchdown of the two feet starting in swing counts,
    # the ones starting in stance at t = 0 do not: 7 or 8 touchdowns per foot.
    assert g["stride_frequency_hz"] == pytest.approx(2.0, abs=0.2)
    assert g["foot_clearance_m"] == pytest.approx(0.08, abs=1e-3)
    knee_f = (constants.DEFAULT_JOINT_POS_RAD[2] + constants.DEFAULT_JOINT_POS_RAD[5]) / 2
    assert g["knee_front_rad"] == pytest.approx(knee_f, abs=0.01)  # sine averages out
    assert g["knee_front_range_rad"] == pytest.approx(0.2, abs=0.01)  # (0.4 + 0) / 2 legs
    assert g["hip_flexion_hind_rad"] == pytest.approx(constants.DEFAULT_JOINT_POS_RAD[7])
    assert g["contact_slip_m_s"] == pytest.approx(0.05)
    assert g["contact_slip_m"] == pytest.approx(0.05 * 4 * 0.6 * 4.0, rel=0.02)
    late = segment_metrics(s, 2.0, 4.0)
    assert late["duty_factor"] == pytest.approx(0.6, abs=0.01)
    assert late["stride_frequency_hz"] == pytest.approx(2.0, abs=0.3)


def test_walking_metrics_skip_the_settling_second_and_average_slip_over_stance_only():
    s = _synthetic_series()
    s.base_height_m[: round(1.0 / DT)] = 0.58  # spawn height while settling: not walking
    s.base_height_m[round(1.0 / DT) :] = np.linspace(0.40, 0.50, s.t_s.size - round(1.0 / DT))
    s.contact_slip_m_s[:, 2] = np.where(s.stance[:, 2], 0.2, 5.0)  # swing speed is not slip
    w = walking_metrics(s)
    assert w["base_height_median_m"] == pytest.approx(0.45, abs=1e-3)
    assert w["base_height_p10_m"] == pytest.approx(0.41, abs=1e-3)
    assert w["stance_contact_slip_per_foot_m_s"] == pytest.approx([0.05, 0.05, 0.2, 0.05])
    assert w["stance_contact_slip_m_s"] == pytest.approx(0.0875)
    text = format_gait({"nominal": nominal_stance(), "segments": [], "walking": w}, [])
    assert "base height median 0.450 m" in text and "0.050 / 0.050 / 0.200 / 0.050" in text
    assert w["stance_fraction_per_foot"] == pytest.approx([0.6] * 4, abs=0.02)
    assert "three legs" not in text


def test_a_leg_held_up_all_run_is_reported_as_a_walk_on_three_legs():
    s = _synthetic_series()
    s.stance[:, 0] = False  # LF never down
    w = walking_metrics(s)
    assert w["stance_fraction_per_foot"][0] == 0.0
    assert w["stance_contact_slip_per_foot_m_s"][0] is None
    text = format_gait({"nominal": nominal_stance(), "segments": [], "walking": w}, [])
    assert "time each foot is down LF/RF/LH/RH 0.00 / 0.60 / 0.60 / 0.60" in text
    assert "warning: LF down < 5% of the time: the robot walks on three legs" in text


def test_replay_of_the_nominal_stance_puts_the_feet_on_the_ground():
    nom = nominal_stance()
    n = 40
    data = BagData(
        state_ns=np.arange(n) * 5_000_000, q=np.tile(constants.DEFAULT_JOINT_POS_RAD, (n, 1)),
        qd=np.zeros((n, 12)), tau=np.zeros((n, 12)), odom_ns=np.arange(n) * 5_000_000,
        pos_w=np.tile([0.0, 0.0, nom["base_height_m"]], (n, 1)),
        quat_wxyz=np.tile([1.0, 0, 0, 0], (n, 1)), lin_vel_b=np.zeros((n, 3)),
        ang_vel_b=np.zeros((n, 3)),
        contacts=np.tile(np.r_[np.full(4, 100.0), np.zeros(8)], (n, 1)),
    )  # fmt: skip
    s = replay(data)
    assert np.abs(s.foot_height_m).max() < 1e-9
    assert np.all(s.contact_slip_m_s == 0) and np.all(s.stance)
    g = gait_summary(data, [(0.0, 0.2)], s)
    assert g["nominal"]["base_height_m"] == pytest.approx(nom["base_height_m"])
    assert g["segments"][0]["duty_factor"] == 1.0
    assert g["segments"][0]["foot_clearance_m"] is None  # no swing at all
    # moving at 1 m/s with rigid legs: every stance foot slides at 1 m/s, centre and contact
    data.lin_vel_b[:] = (1.0, 0.0, 0.0)
    s = replay(data)
    np.testing.assert_allclose(s.contact_slip_m_s, 1.0, atol=1e-9)
    np.testing.assert_allclose(s.centre_slip_m_s, 1.0, atol=1e-9)
