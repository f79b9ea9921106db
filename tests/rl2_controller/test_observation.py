import numpy as np
import pytest

from anymal_sim import constants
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
    t["joint_pos_rad"] = np.tile(constants.DEFAULT_JOINT_POS_RAD, (2, 1))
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


# Argument of build_observation -> the layout term it fills.
_TERM_OF = {
    "base_lin_vel_b": "base_lin_vel",
    "base_ang_vel_b": "base_ang_vel",
    "projected_gravity_b": "projected_gravity",
    "velocity_command": "velocity_command",
    "joint_pos_rad": "joint_pos",
    "joint_vel_rad_s": "joint_vel",
    "last_action": "last_action",
    "height_scan": "height_scan",
}


@pytest.mark.parametrize(
    ("observation", "scan", "expected"),
    [
        ("with_lin_vel", False, [("base_lin_vel", 0, 3), ("base_ang_vel", 3, 6),
                                 ("projected_gravity", 6, 9), ("velocity_command", 9, 12),
                                 ("joint_pos", 12, 24), ("joint_vel", 24, 36),
                                 ("last_action", 36, 48)]),
        ("no_lin_vel", False, [("base_ang_vel", 0, 3), ("projected_gravity", 3, 6),
                               ("velocity_command", 6, 9), ("joint_pos", 9, 21),
                               ("joint_vel", 21, 33), ("last_action", 33, 45)]),
        ("with_lin_vel", True, None),
        ("no_lin_vel", True, None),
    ],
)  # fmt: skip
def test_layout_of_each_variant_is_the_documented_order_and_sizes(observation, scan, expected):
    layout = obs_lib.obs_layout(scan, observation)
    proprio = obs_lib.proprio_dim(observation)
    if expected is None:  # the scan follows the proprioceptive terms
        scan_range = ("height_scan", proprio, proprio + 187)
        expected = [*obs_lib.obs_layout(False, observation), scan_range]
    assert layout == expected
    assert (
        layout[-1][2]
        == obs_lib.obs_dim(observation, scan)
        == len(obs_lib.noise_scale_vector(scan, observation))
    )


def test_height_scan_size_is_the_terrain_managers_grid():
    from terrain_manager.height_scan import NUM_SCAN_POINTS

    assert obs_lib.HEIGHT_SCAN_POINTS == NUM_SCAN_POINTS == 17 * 11
    assert obs_lib.SENSOR_OBS_DIM == 48 + NUM_SCAN_POINTS


@pytest.mark.parametrize("observation", sorted(obs_lib.OBSERVATIONS))
@pytest.mark.parametrize("scan", [False, True])
def test_build_observation_puts_each_term_at_its_layout_range(observation, scan):
    n = 3
    values = {  # a distinct constant per term, so a misplaced term shows
        arg: np.full((n, size), float(i + 1))
        for i, (arg, size) in enumerate(
            [("base_lin_vel_b", 3), ("base_ang_vel_b", 3), ("projected_gravity_b", 3),
             ("velocity_command", 3), ("joint_pos_rad", 12), ("joint_vel_rad_s", 12),
             ("last_action", 12), ("height_scan", 187)]
        )
    }  # fmt: skip
    if not scan:
        del values["height_scan"]
    obs = obs_lib.build_observation(**values, observation=observation)
    assert obs.dtype == np.float32 and obs.shape == (n, obs_lib.obs_dim(observation, scan))
    ranges = {name: (a, b) for name, a, b in obs_lib.obs_layout(scan, observation)}
    for arg, value in values.items():
        term = _TERM_OF[arg]
        if term not in ranges:  # no_lin_vel drops the base linear velocity
            assert observation == "no_lin_vel" and term == "base_lin_vel"
            continue
        a, b = ranges[term]
        want = value - constants.DEFAULT_JOINT_POS_RAD if term == "joint_pos" else value
        np.testing.assert_array_equal(obs[:, a:b], want.astype(np.float32))


def test_build_observation_refuses_a_height_scan_of_the_wrong_size():
    with pytest.raises(ValueError, match="expected 235"):
        obs_lib.build_observation(**_terms(), height_scan=np.zeros((2, 186)))
