"""actuator_net.factory.make_actuator: what the trainers, the evaluation tools, sim2sim and the
actuator node build from an actuator name, and how each failure is reported.
"""

import pytest

from actuator_net.factory import ActuatorLoadError, make_actuator
from actuator_net.ideal_pd import IdealPD
from actuator_net.net import LearnedActuator
from actuator_net.sea import SeaActuator


def test_ideal_pd_runs_inside_mujoco_unless_explicit_torques_are_asked_for():
    pd = make_actuator("ideal_pd", 4)
    assert isinstance(pd, IdealPD) and pd.mujoco_pd_gains == (pd.kp, pd.kd)
    assert make_actuator("ideal_pd", 1, explicit_pd=True).mujoco_pd_gains is None


def test_learned_and_sea_models_are_built_for_the_number_of_robots():
    assert isinstance(make_actuator("sea", 3), SeaActuator)
    net = make_actuator("learned", 3)
    assert isinstance(net, LearnedActuator) and net.num_envs == 3


def test_failures_raise_the_callers_error_type_with_a_one_line_reason(tmp_path):
    with pytest.raises(ActuatorLoadError, match="model must be one of"):
        make_actuator("lstm", 1)
    with pytest.raises(SystemExit, match="actuator weights not found"):
        make_actuator("learned", 1, weights=str(tmp_path / "missing.pt"), error=SystemExit)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="corrupt or incompatible"):
        make_actuator("learned", 1, weights=str(corrupt), error=ValueError)
