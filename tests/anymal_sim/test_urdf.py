"""The generated URDF is the MJCF: same joints, axes, limits, masses, and the same foot positions
when a state goes through the URDF / TF path instead of MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from anymal_sim import constants, urdf
from anymal_sim.model import build_model

urdf_parser = pytest.importorskip(
    "urdf_parser_py.urdf", reason="dev extra urdf-parser-py is not installed"
)


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.fixture(scope="module")
def robot(model):
    return urdf_parser.URDF.from_xml_string(urdf.urdf_xml(model))


def test_urdf_joints_match_the_mjcf_names_order_axes_and_limits(model, robot):
    revolute = [j for j in robot.joints if j.type == "revolute"]
    assert [j.name for j in revolute] == list(constants.JOINT_NAMES)
    for j in revolute:
        mj = model.joint(j.name)
        np.testing.assert_allclose(j.axis, mj.axis, atol=1e-9)
        np.testing.assert_allclose([j.limit.lower, j.limit.upper], mj.range, atol=1e-8)
        assert j.limit.effort == constants.TORQUE_LIMIT_NM
        assert j.limit.velocity == constants.VELOCITY_LIMIT_RAD_S
        assert j.child == model.body(mj.bodyid[0]).name


def test_urdf_link_masses_and_inertia_traces_match_the_mjcf(model, robot):
    links = {link.name: link for link in robot.links}
    for b in range(1, model.nbody):
        link = links[model.body(b).name]
        assert link.inertial.mass == pytest.approx(model.body_mass[b], rel=1e-8)
        i = link.inertial.inertia
        assert i.ixx + i.iyy + i.izz == pytest.approx(model.body_inertia[b].sum(), rel=1e-8)
    total = sum(lk.inertial.mass for lk in robot.links if lk.inertial is not None)
    assert total == pytest.approx(model.body_mass.sum(), rel=1e-8)
    n_geoms = sum(len(lk.collisions) for lk in robot.links)
    assert n_geoms == model.ngeom - 1  # every robot geom; the ground is not the robot's


def test_tf_tree_is_complete_and_connected_for_one_state(model):
    joints = urdf.link_tree(model)
    moving = urdf.tf_rows(
        joints, dict(zip(constants.JOINT_NAMES, constants.DEFAULT_JOINT_POS_RAD))
    )
    static = urdf.tf_rows(joints, {}, kinds=("fixed",))
    edges = [("odom", constants.BASE_BODY)] + [(p, c) for p, c, _, _ in moving + static]
    children = [c for _, c in edges]
    assert len(children) == len(set(children)), "a frame with two parents"
    parent = dict((c, p) for p, c in edges)
    frames = {model.body(b).name for b in range(1, model.nbody)}
    frames |= {urdf.IMU_FRAME, *constants.FOOT_NAMES}
    assert set(children) == frames
    for f in frames:  # every frame reaches odom
        seen = set()
        while f != "odom":
            assert f not in seen
            seen.add(f)
            f = parent[f]


def _rpy_matrix(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis, q):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(q) * kx + (1 - np.cos(q)) * kx @ kx


def _parsed_urdf_fk(robot, q_by_name, base_pos, base_mat):
    """World poses from the parsed URDF alone (independent of anymal_sim.urdf's math)."""
    poses = {"base": (np.asarray(base_pos), base_mat)}
    pending = list(robot.joints)
    while pending:
        j = pending.pop(0)
        if j.parent not in poses:
            pending.append(j)
            continue
        p, r = poses[j.parent]
        local = _rpy_matrix(j.origin.rpy)
        if j.type == "revolute":
            local = local @ _axis_angle(j.axis, q_by_name[j.name])
        poses[j.child] = (p + r @ np.asarray(j.origin.xyz), r @ local)
    return poses


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_feet_through_the_urdf_and_tf_path_match_mujoco_within_1_mm(model, robot, seed):
    rng = np.random.default_rng(seed)
    q = constants.DEFAULT_JOINT_POS_RAD + rng.uniform(-0.5, 0.5, 12)
    base_pos = rng.uniform(-1, 1, 3)
    base_quat = rng.standard_normal(4)
    base_quat /= np.linalg.norm(base_quat)
    d = mujoco.MjData(model)
    d.qpos[0:3], d.qpos[3:7] = base_pos, base_quat
    for name, value in zip(constants.JOINT_NAMES, q):
        d.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, d)
    q_by_name = dict(zip(constants.JOINT_NAMES, q))
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, base_quat)
    parsed = _parsed_urdf_fk(robot, q_by_name, base_pos, mat.reshape(3, 3))
    chained = urdf.forward_kinematics(urdf.link_tree(model), q_by_name, base_pos, base_quat)
    for foot in constants.FOOT_NAMES:
        expected = d.site_xpos[model.site(foot).id]
        assert np.linalg.norm(parsed[foot][0] - expected) < 1e-3
        assert np.linalg.norm(chained[foot][0] - expected) < 1e-3
    for b in range(2, model.nbody):  # every body frame, orientation included
        name = model.body(b).name
        np.testing.assert_allclose(parsed[name][1], d.xmat[b].reshape(3, 3), atol=1e-9)
        np.testing.assert_allclose(chained[name][0], d.xpos[b], atol=1e-9)
