"""Scenarios and resolved friction timelines: the inputs both the ROS run and the env replay."""

from __future__ import annotations

import numpy as np
import pytest

from anymal_bringup.scenario import Scenario
from anymal_sim import constants, lockstep
from terrain_manager.friction import FrictionSampler, FrictionSchedule
from terrain_manager.timeline import resolve_changes, to_schedule


def test_default_scenario_is_30_s_of_ri_with_a_walking_schedule():
    s = Scenario()
    assert s.duration_s == 30.0 and s.friction == "RI" and s.policy_steps == 1500
    np.testing.assert_array_equal(s.command_at_ns(0), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(s.command_at_ns(lockstep.seconds_to_ns(1.0)), [0.6, 0.0, 0.0])
    np.testing.assert_array_equal(s.command_at_ns(lockstep.seconds_to_ns(0.98)), [0.0, 0.0, 0.0])


def test_scenario_yaml_round_trip_and_validation(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration_s: 4\nfriction: fi 0.1\nseed: 3\ncmd_vel:\n  - [0, 0.5, 0, 0]\n")
    s = Scenario.from_yaml(path)
    assert (s.duration_s, s.friction, s.seed) == (4.0, "0.1", 3)
    assert s.cmd_vel == ((0.0, 0.5, 0.0, 0.0),)
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration_s: 4\nspeed: 2\n")
    with pytest.raises(ValueError, match="unknown scenario keys"):
        Scenario.from_yaml(bad)
    with pytest.raises(ValueError, match="start at 0"):
        Scenario(cmd_vel=((1.0, 0.0, 0.0, 0.0),))
    with pytest.raises(ValueError):
        Scenario(friction="ice")


def test_ri_timeline_matches_the_training_sampler_step_by_step():
    changes = resolve_changes("RI", 40.0, constants.POLICY_DT_S, seed=7)
    assert len(changes) >= 4 and changes[0].time_s == 0.0
    gaps = np.diff([c.time_s for c in changes])
    assert np.all((gaps >= 5.0 - 1e-6) & (gaps <= 10.0 + constants.POLICY_DT_S))
    sampler = FrictionSampler("RI", 1, np.random.default_rng(7))
    seen = [(0.0, sampler.static[0], sampler.dynamic[0])]
    for i in range(1, 2001):
        if sampler.step(constants.POLICY_DT_S).size:
            seen.append((i * constants.POLICY_DT_S, sampler.static[0], sampler.dynamic[0]))
    assert [(c.time_s, c.static, c.dynamic) for c in changes] == seen
    assert all(c.mujoco_mu == min(c.static, c.dynamic) for c in changes)


def test_fixed_and_yaml_conditions(tmp_path):
    assert [(c.static, c.dynamic) for c in resolve_changes("0.5", 30, 0.02)] == [(0.5, 0.5)]
    path = tmp_path / "f.yaml"
    path.write_text(
        "schedule:\n  - {time_s: 0, fi: 1.0}\n  - {time_s: 3, static: 0.4, dynamic: 0.2}\n"
    )
    changes = resolve_changes(str(path), 30, 0.02)
    assert [(c.time_s, c.mujoco_mu) for c in changes] == [(0.0, 1.0), (3.0, 0.2)]


def test_env_schedule_is_shifted_half_a_step_so_the_float_clock_is_unambiguous():
    changes = resolve_changes("RI", 30.0, constants.POLICY_DT_S, seed=0)
    schedule = to_schedule(changes, shift_s=-0.5 * constants.POLICY_DT_S)
    assert isinstance(schedule, FrictionSchedule) and schedule.entries[0].time_s == 0.0
    # The env's clock after i steps is a float sum of 0.02; the change must land on step i.
    sampler = FrictionSampler(schedule, 1, np.random.default_rng(0))
    applied = []
    for i in range(1, 1501):
        if sampler.step(constants.POLICY_DT_S).size:
            applied.append(round(i * constants.POLICY_DT_S, 6))
    assert applied == [round(c.time_s, 6) for c in changes[1:]]
