import numpy as np
import pytest

from anymal_sim import constants as C
from rl2_controller import observation as obs_lib


def _terms(n: int = 2) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        "base_lin_vel_b": rng.normal(size=(n, 3)),
        "base_ang_vel_b": rng.normal(size=(n, 3)),
        "projected_gravity_b": rng.normal(size=(n, 3)),
        "velocity_command": rng.normal(size=(n, 3)),
        "joint_pos_rad": rng.normal(size=(n, 12)),
        "joint_vel_rad_s": rng.normal(size=(n, 12)),
        "last_action": rng.normal(size=(n, 12)),
    }


def test_no_lin_vel_variant_is_the_full_vector_without_base_linear_velocity():
    t = _terms()
    full = obs_lib.build_observation(**t)
    blind = obs_lib.build_observation(**t, observation="no_lin_vel")
    assert full.shape == (2, 48) and blind.shape == (2, obs_lib.NO_LIN_VEL_OBS_DIM) == (2, 45)
    np.testing.assert_array_equal(blind, full[:, 3:])
    layout = {name: (a, b) for name, a, b in obs_lib.obs_layout(observation="no_lin_vel")}
    assert "base_lin_vel" not in layout and layout["base_ang_vel"] == (0, 3)
    assert obs_lib.noise_scale_vector(observation="no_lin_vel").shape == (45,)


def test_joint_positions_are_relative_to_the_default_pose():
    t = _terms()
    t["joint_pos_rad"] = np.tile(C.DEFAULT_JOINT_POS_RAD, (2, 1))
    obs = obs_lib.build_observation(**t)
    start, stop = next((a, b) for n, a, b in obs_lib.obs_layout() if n == "joint_pos")
    np.testing.assert_allclose(obs[:, start:stop], 0.0, atol=1e-7)


def test_bad_observation_variant_name_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown observation variant 'blind'.*no_lin_vel"):
        obs_lib.build_observation(**_terms(), observation="blind")
    with pytest.raises(ValueError, match="unknown observation variant"):
        obs_lib.obs_dim("45")


def test_privileged_layout_is_contiguous_and_documented():
    layout = obs_lib.privileged_layout()
    names = [n for n, _, _ in layout]
    assert names[:2] == ["friction_static", "friction_dynamic"]
    assert layout[-1][2] == obs_lib.PRIVILEGED_DIM == 24
    assert all(a[2] == b[1] for a, b in zip(layout, layout[1:]))
    scan = obs_lib.privileged_layout(with_height_scan=True)
    assert scan[-1] == ("height_scan", 24, 24 + 187) and obs_lib.privileged_dim(True) == 211
