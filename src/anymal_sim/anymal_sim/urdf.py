"""A URDF of the simulated robot, generated from the compiled MJCF (the one source of truth).

`python -m anymal_sim.urdf > anymal_c.urdf` writes it. Links are the MuJoCo bodies (mass, centre
of mass and principal inertia from the compiled model, collision geoms as URDF primitives, used
for both visual and collision); the twelve hinges become revolute joints with their axes, ranges
and the ANYdrive torque and speed limits; fixed frames are added for the IMU (`imu_link`, the
frame of /imu) and the four feet (`<leg>_FOOT`, at the foot sphere centres). `link_tree` gives
the same frames as data for forward kinematics (the state publisher's /tf).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from anymal_sim import constants
from anymal_sim.model import build_model

ROBOT_NAME: str = "anymal_c"
IMU_FRAME: str = "imu_link"  # frame_id of /imu (state_messages)
IMU_SITE: str = "imu"


@dataclass(frozen=True)
class Joint:
    """One URDF joint: child frame = parent frame * origin (* rotation about `axis` by q)."""

    name: str
    kind: str  # "revolute" | "fixed"
    parent: str
    child: str
    xyz: np.ndarray  # (3,) m, in the parent frame
    quat_wxyz: np.ndarray  # (4,) origin rotation
    axis: np.ndarray | None = None
    limits_rad: tuple[float, float] | None = None


def quat_to_rpy(q_wxyz: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a unit quaternion."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q_wxyz, dtype=np.float64))
    r = mat.reshape(3, 3)
    pitch = np.arcsin(-np.clip(r[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(r[2, 1], r[2, 2]), pitch, np.arctan2(r[1, 0], r[0, 0])])


def link_tree(model: mujoco.MjModel | None = None) -> list[Joint]:
    """URDF joints in parent-before-child order: the hinges, then the fixed IMU and foot frames."""
    m = model if model is not None else build_model()
    joints: list[Joint] = []
    for b in range(2, m.nbody):  # body 0 is the world, body 1 the floating base
        body_joints = [j for j in range(m.njnt) if m.jnt_bodyid[j] == b]
        if len(body_joints) != 1 or m.jnt_type[body_joints[0]] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ValueError(f"body {m.body(b).name} must have exactly one hinge")
        j = body_joints[0]
        if np.any(m.jnt_pos[j] != 0):
            raise ValueError(f"joint {m.joint(j).name}: anchor must be the body origin")
        limited = bool(m.jnt_limited[j])
        joints.append(
            Joint(
                name=m.joint(j).name, kind="revolute", parent=m.body(m.body_parentid[b]).name,
                child=m.body(b).name, xyz=m.body_pos[b].copy(), quat_wxyz=m.body_quat[b].copy(),
                axis=m.jnt_axis[j].copy(),
                limits_rad=tuple(float(x) for x in m.jnt_range[j]) if limited else None,
            )
        )  # fmt: skip
    sites = [(IMU_SITE, IMU_FRAME)] + [(f, f) for f in constants.FOOT_NAMES]
    for site, frame in sites:
        s = m.site(site).id
        joints.append(
            Joint(
                name=f"{frame}_fixed", kind="fixed", parent=m.body(m.site_bodyid[s]).name,
                child=frame, xyz=m.site_pos[s].copy(), quat_wxyz=m.site_quat[s].copy(),
            )
        )  # fmt: skip
    return joints


def joint_transform(joint: Joint, q_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(translation, quaternion w, x, y, z) of `joint.child` in `joint.parent` at angle q."""
    quat = np.asarray(joint.quat_wxyz, dtype=np.float64).copy()
    if joint.kind == "revolute":
        spin = np.zeros(4)
        mujoco.mju_axisAngle2Quat(spin, np.asarray(joint.axis, dtype=np.float64), float(q_rad))
        mujoco.mju_mulQuat(quat, quat.copy(), spin)
    return np.asarray(joint.xyz, dtype=np.float64).copy(), quat


def forward_kinematics(
    joints: list[Joint],
    joint_pos_rad: dict[str, float],
    base_pos_w: np.ndarray | None = None,
    base_quat_wxyz: np.ndarray | None = None,
    base: str = constants.BASE_BODY,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World pose (position, quaternion w, x, y, z) of every frame by chaining `joints`.

    The same chain of transforms that /tf carries (odom -> base -> ...), so a TF consumer that
    composes them gets these poses.
    """
    pos = np.zeros(3) if base_pos_w is None else np.asarray(base_pos_w, float)
    quat = np.array([1.0, 0, 0, 0]) if base_quat_wxyz is None else np.asarray(base_quat_wxyz)
    poses = {base: (pos, quat.astype(float))}
    for j in joints:
        p_parent, q_parent = poses[j.parent]
        xyz, quat = joint_transform(j, joint_pos_rad.get(j.name, 0.0))
        rotated, q_child = np.zeros(3), np.zeros(4)
        mujoco.mju_rotVecQuat(rotated, xyz, q_parent)
        mujoco.mju_mulQuat(q_child, q_parent, quat)
        poses[j.child] = (p_parent + rotated, q_child)
    return poses


def tf_rows(
    joints: list[Joint], joint_pos_rad: dict[str, float], kinds: tuple[str, ...] = ("revolute",)
) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(parent, child, translation, quaternion w, x, y, z) of the `kinds` joints: what /tf
    (revolute, at the joint angles) and /tf_static (fixed) carry.
    """
    rows = []
    for j in joints:
        if j.kind in kinds:
            xyz, quat = joint_transform(j, joint_pos_rad.get(j.name, 0.0))
            rows.append((j.parent, j.child, xyz, quat))
    return rows


def _f(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _geom_xml(m: mujoco.MjModel, g: int) -> str | None:
    size, kind = m.geom_size[g], m.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        shape = f'<box size="{_f(2 * size)}"/>'
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        shape = f'<cylinder radius="{size[0]:.9g}" length="{2 * size[1]:.9g}"/>'
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        shape = f'<sphere radius="{size[0]:.9g}"/>'
    else:
        return None
    origin = f'<origin xyz="{_f(m.geom_pos[g])}" rpy="{_f(quat_to_rpy(m.geom_quat[g]))}"/>'
    rgba = " ".join(f"{float(v):.4g}" for v in m.geom_rgba[g])
    name = quoteattr(m.geom(g).name)
    return (
        f"    <visual name={name}>{origin}<geometry>{shape}</geometry>"
        f'<material name="c{g}"><color rgba="{rgba}"/></material></visual>\n'
        f"    <collision name={name}>{origin}<geometry>{shape}</geometry></collision>\n"
    )


def _link_xml(m: mujoco.MjModel, b: int) -> str:
    i = m.body_inertia[b]
    rpy = _f(quat_to_rpy(m.body_iquat[b]))
    inertial = (
        f'    <inertial><origin xyz="{_f(m.body_ipos[b])}" rpy="{rpy}"/>'
        f'<mass value="{m.body_mass[b]:.9g}"/><inertia ixx="{i[0]:.9g}" ixy="0" ixz="0" '
        f'iyy="{i[1]:.9g}" iyz="0" izz="{i[2]:.9g}"/></inertial>\n'
    )
    geoms = [_geom_xml(m, g) for g in range(m.ngeom) if m.geom_bodyid[g] == b]
    return (
        f'  <link name="{m.body(b).name}">\n{inertial}{"".join(x for x in geoms if x)}  </link>\n'
    )


def _joint_xml(j: Joint) -> str:
    head = f'  <joint name="{j.name}" type="{j.kind}">'
    body = (
        f'<parent link="{j.parent}"/><child link="{j.child}"/>'
        f'<origin xyz="{_f(j.xyz)}" rpy="{_f(quat_to_rpy(j.quat_wxyz))}"/>'
    )
    if j.kind == "revolute":
        lo, hi = j.limits_rad if j.limits_rad is not None else (-np.pi, np.pi)
        body += (
            f'<axis xyz="{_f(j.axis)}"/><limit lower="{lo:.9g}" upper="{hi:.9g}" '
            f'effort="{constants.TORQUE_LIMIT_NM:g}" '
            f'velocity="{constants.VELOCITY_LIMIT_RAD_S:g}"/>'
        )
    return f"{head}{body}</joint>\n"


def urdf_xml(model: mujoco.MjModel | None = None) -> str:
    """The URDF document (str) of `model` (default: the project's physics model)."""
    m = model if model is not None else build_model()
    joints = link_tree(m)
    links = "".join(_link_xml(m, b) for b in range(1, m.nbody))
    frames = "".join(
        f'  <link name="{j.child}"/>\n' for j in joints if j.kind == "fixed"
    )  # massless frames
    return (
        f'<?xml version="1.0"?>\n<!-- Generated by anymal_sim.urdf from the MJCF; do not edit. -->'
        f'\n<robot name="{ROBOT_NAME}">\n{links}{frames}{"".join(map(_joint_xml, joints))}'
        "</robot>\n"
    )


def main() -> None:
    sys.stdout.write(urdf_xml())


if __name__ == "__main__":
    main()
