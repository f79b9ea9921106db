import mujoco
import numpy as np
import pytest

from anymal_sim import constants
from anymal_sim.model import build_spec
from terrain_manager.friction import (
    FrictionSampler,
    FrictionSchedule,
    mujoco_coefficient,
    normalize_condition,
)


def _slide_distance_on_tilted_ground(mu: float, tilt_rad: float, duration_s: float = 1.0) -> float:
    """A 10 kg box resting on our ground geom under gravity tilted by `tilt_rad` (a slope)."""
    spec = build_spec()
    box = spec.worldbody.add_body(name="probe", pos=[5.0, 0, 0.1])
    box.add_freejoint()
    box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1], mass=10.0)
    model = spec.compile()
    model.geom_friction[model.geom(constants.GROUND_GEOM).id, 0] = mujoco_coefficient(mu, mu)
    model.opt.gravity[:] = [9.81 * np.sin(tilt_rad), 0.0, -9.81 * np.cos(tilt_rad)]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    adr = model.jnt_qposadr[model.joint(model.body("probe").jntadr[0]).id]
    for _ in range(int(0.2 / model.opt.timestep)):  # settle with no tilt
        model.opt.gravity[:] = [0, 0, -9.81]
        mujoco.mj_step(model, data)
    x0 = data.qpos[adr]
    model.opt.gravity[:] = [9.81 * np.sin(tilt_rad), 0.0, -9.81 * np.cos(tilt_rad)]
    for _ in range(int(duration_s / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return float(data.qpos[adr] - x0)


@pytest.mark.parametrize("mu", [0.1, 0.5])
def test_body_slides_only_when_the_slope_exceeds_the_friction_coefficient(mu):
    critical = np.arctan(mu)
    stays = _slide_distance_on_tilted_ground(mu, critical * 0.8)
    slides = _slide_distance_on_tilted_ground(mu, critical * 1.2)
    assert abs(stays) < 0.01, f"mu={mu}: slid {stays:.3f} m below the critical angle"
    assert slides > 0.1, f"mu={mu}: only slid {slides:.3f} m above the critical angle"


def test_mujoco_coefficient_is_the_smaller_of_static_and_dynamic():
    np.testing.assert_allclose(mujoco_coefficient([0.8, 0.2], [0.5, 0.6]), [0.5, 0.2])


@pytest.mark.parametrize(
    "name,expected",
    [("0.1", "0.1"), (0.5, "0.5"), ("FI1.0", "1.0"), ("fi 0.10", "0.1"), (1, "1.0"), ("rr", "RR")],
)
def test_condition_names_are_normalized(name, expected):
    assert normalize_condition(name) == expected


@pytest.mark.parametrize("name", ["0.3", "slippery", "", None, "0.06", 0.14, "FI0.96"])
def test_unknown_condition_is_a_value_error(name):
    with pytest.raises(ValueError):
        normalize_condition(name)


def test_fixed_condition_sets_equal_static_and_dynamic():
    s = FrictionSampler("0.1", 4, np.random.default_rng(0))
    np.testing.assert_allclose(s.static, 0.1)
    np.testing.assert_allclose(s.dynamic, 0.1)
    assert s.step(1.0).size == 0


def test_random_reset_redraws_only_at_reset_and_independently():
    s = FrictionSampler("RR", 1000, np.random.default_rng(0))
    assert not np.allclose(s.static, s.dynamic)
    before = s.coefficient.copy()
    assert s.step(30.0).size == 0
    np.testing.assert_array_equal(s.coefficient, before)
    s.reset(np.arange(10))
    assert np.all(s.coefficient[:10] != before[:10])
    np.testing.assert_array_equal(s.coefficient[10:], before[10:])
    assert 0.0 <= s.static.min() and s.static.max() <= 1.0


def test_random_interval_redraws_every_5_to_10_seconds():
    s = FrictionSampler("RI", 200, np.random.default_rng(1))
    changes = np.zeros(200, dtype=int)
    first_change = np.full(200, np.inf)
    t = 0.0
    for _ in range(int(30.0 / 0.02)):
        t += 0.02
        ids = s.step(0.02)
        changes[ids] += 1
        first_change[ids] = np.minimum(first_change[ids], t)
    assert np.all(first_change >= 5.0 - 1e-9) and np.all(first_change <= 10.0 + 0.02)
    assert np.all((changes >= 3) & (changes <= 6))  # 30 s / [5, 10] s


def test_yaml_schedule_switches_at_the_given_times(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(
        "schedule:\n  - {time_s: 0, fi: 1.0}\n  - {time_s: 5, static: 0.3, dynamic: 0.1}\n"
    )
    sched = FrictionSchedule.from_yaml(p)
    s = FrictionSampler(sched, 1, np.random.default_rng(0))
    assert s.coefficient[0] == 1.0
    assert s.step(4.9).size == 0
    assert s.step(0.2).tolist() == [0]
    assert s.coefficient[0] == pytest.approx(0.1)


@pytest.mark.parametrize(
    "text",
    [
        "schedule: [{time_s: 0, fi: 1.0}, {time_s: 0, fi: 0.5}]",  # not increasing
        "schedule: [{time_s: 1, fi: 1.0}]",  # does not start at 0
        "schedule: [{time_s: 0, fi: -1}]",  # negative friction
        "schedule: [{time_s: 0, mu: 1}]",  # unknown key
        "schedule: [{time_s: 0, static: 1}]",  # half a pair
        "schedule: {time_s: 0}",  # not a list
        "schedule: [{time_s: 0, fi: 1.0}",  # malformed YAML
        "friction: 1",  # no schedule
    ],
)
def test_malformed_schedules_are_value_errors(tmp_path, text):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ValueError):
        FrictionSchedule.from_yaml(p)
