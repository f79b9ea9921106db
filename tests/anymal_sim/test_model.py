import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from anymal_sim import constants
from anymal_sim.model import HeightField, build_model, describe


def test_model_cli_prints_one_json_line_with_mass_joints_and_foot_radius():
    out = (
        subprocess.run(
            [sys.executable, "-m", "anymal_sim.model"], capture_output=True, text=True, check=True
        )
        .stdout.strip()
        .splitlines()
    )
    assert len(out) == 1
    info = json.loads(out[0])
    assert info["total_mass_kg"] == pytest.approx(44.96, abs=0.01)
    assert info["joint_names"] == list(constants.JOINT_NAMES)
    assert info["foot_radius_m"] == pytest.approx(0.03)
    assert info["num_bodies"] == 13


def test_feet_sit_where_the_urdf_puts_them_at_zero_joint_angles():
    m = build_model()
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0
    d.qpos[3] = 1.0
    mujoco.mj_forward(m, d)
    for foot, (sx, sy) in zip(constants.FOOT_NAMES, [(1, 1), (1, -1), (-1, 1), (-1, -1)]):
        np.testing.assert_allclose(
            d.geom(foot).xpos, [sx * 0.44775, sy * 0.30116, 1.0 - 0.60047], atol=1e-6
        )


def test_joint_axes_give_the_default_pose_its_knee_forward_stance():
    """Front knees bend backwards (foot behind the knee) with KFE = -0.8, hind ones forward."""
    m = build_model()
    d = mujoco.MjData(m)
    d.qpos[2], d.qpos[3] = 1.0, 1.0
    d.qpos[7:] = constants.DEFAULT_JOINT_POS_RAD
    mujoco.mj_forward(m, d)
    lf_knee = d.body("LF_SHANK").xpos
    lf_foot = d.geom("LF_FOOT").xpos
    lh_knee = d.body("LH_SHANK").xpos
    lh_foot = d.geom("LH_FOOT").xpos
    assert lf_foot[0] > lf_knee[0] - 0.2 and lh_foot[0] < lh_knee[0] + 0.2
    # Feet stay roughly under the hips: standing height of the base ~0.5 m.
    assert 0.45 < 1.0 - lf_foot[2] < 0.6


def test_ground_has_contact_priority_over_the_feet():
    m = build_model()
    assert (
        m.geom_priority[m.geom(constants.GROUND_GEOM).id] > m.geom_priority[m.geom("LF_FOOT").id]
    )


def test_heightfield_scene_compiles_and_keeps_exact_heights():
    h = np.zeros((21, 31))
    h[10, 15] = 0.2
    m = build_model(terrain=HeightField(h, 0.1))
    assert describe(m)["num_bodies"] == 13
    data = m.hfield_data.reshape(21, 31)
    assert data[10, 15] == pytest.approx(1.0) and data[0, 0] == pytest.approx(0.0)


@pytest.mark.parametrize("bad", [np.zeros(5), np.full((3, 3), np.nan)])
def test_heightfield_rejects_bad_grids(bad):
    with pytest.raises(ValueError):
        HeightField(bad, 0.1)
