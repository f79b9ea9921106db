"""The simulator's per-step output messages, serialized once and patched in place.

The layouts of the two Float64MultiArray topics are defined in `message_layouts` (ROS-free, so
the bag analysis reads them by the same names); their MultiArrayDimension labels are built here.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from anymal_ros.raw_messages import RawTemplate
from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld
from anymal_sim.message_layouts import (
    CONTACT_FORCE,
    CONTACT_ROWS,
    CONTACT_SLIP,
    CONTACT_THIGH,
    CONTACTS_SIZE,
    FRICTION_FIELDS,
    FRICTION_SIZE,
    NUM_FEET,
)

XYZW = [1, 2, 3, 0]  # wxyz (MuJoCo) -> xyzw (geometry_msgs/Quaternion) index order


def _xyz(prefix: str, axes: str = "xyz") -> list[str]:
    return [f"{prefix}.{a}" for a in axes]


def contacts_layout() -> list[MultiArrayDimension]:
    """(3 x 4) row-major: rows CONTACT_ROWS, columns the feet LF, RF, LH, RH."""
    n = NUM_FEET
    return [
        MultiArrayDimension(label=",".join(CONTACT_ROWS), size=len(CONTACT_ROWS), stride=3 * n),
        MultiArrayDimension(label=",".join(constants.FOOT_NAMES), size=n, stride=n),
    ]


def friction_layout() -> list[MultiArrayDimension]:
    n = FRICTION_SIZE
    return [MultiArrayDimension(label=",".join(FRICTION_FIELDS), size=n, stride=n)]


class StateMessages:
    """Clock, JointState, Imu, Odometry and contacts of one robot as CDR bytes per step."""

    def __init__(self) -> None:
        zeros = np.zeros(constants.NUM_JOINTS)
        self.clock = RawTemplate(Clock(), {})
        js = JointState(
            name=list(constants.JOINT_NAMES), position=zeros, velocity=zeros, effort=zeros
        )
        self.joints = RawTemplate(
            js, {"position": "position", "velocity": "velocity", "effort": "effort"}
        )
        imu = Imu()
        imu.header.frame_id = "imu_link"
        self.imu = RawTemplate(
            imu,
            {
                "orientation_xyzw": _xyz("orientation", "xyzw"),
                "angular_velocity": _xyz("angular_velocity"),
                "linear_acceleration": _xyz("linear_acceleration"),
            },
        )
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.child_frame_id = constants.BASE_BODY
        self.odom = RawTemplate(
            odom,
            {
                "position": _xyz("pose.pose.position"),
                "orientation_xyzw": _xyz("pose.pose.orientation", "xyzw"),
                "linear": _xyz("twist.twist.linear"),
                "angular": _xyz("twist.twist.angular"),
            },
        )
        contacts = Float64MultiArray(data=np.zeros(CONTACTS_SIZE))
        contacts.layout.dim = contacts_layout()
        self.contacts = RawTemplate(contacts, {"data": "data"}, stamp=False)

    def fill(
        self, w: BatchWorld, stamp_ns: int, with_clock: bool
    ) -> tuple[bytes | None, bytes, bytes, bytes, bytes]:
        """(clock or None, joint states, IMU, odometry, contacts) of world 0 at `stamp_ns`."""
        clock = None
        if with_clock:
            self.clock.set_stamp(stamp_ns)
            clock = self.clock.data()
        raw = self.joints
        raw.set_stamp(stamp_ns)
        raw.views["position"][:] = w.joint_pos_rad[0]
        raw.views["velocity"][:] = w.joint_vel_rad_s[0]
        raw.views["effort"][:] = w.joint_torque_nm[0]
        joints = raw.data()
        raw = self.imu
        raw.set_stamp(stamp_ns)
        raw.views["orientation_xyzw"][:] = w.imu_quat_wxyz[0, XYZW]
        raw.views["angular_velocity"][:] = w.imu_ang_vel_b[0]
        raw.views["linear_acceleration"][:] = w.imu_lin_acc_b[0]
        imu = raw.data()
        raw = self.odom
        raw.set_stamp(stamp_ns)
        raw.views["position"][:] = w.base_pos_w[0]
        raw.views["orientation_xyzw"][:] = w.base_quat_wxyz[0, XYZW]
        raw.views["linear"][:] = w.base_lin_vel_b[0]
        raw.views["angular"][:] = w.base_ang_vel_b[0]
        odom = raw.data()
        data = self.contacts.views["data"]
        data[CONTACT_FORCE] = w.foot_contact_force_n[0]
        data[CONTACT_SLIP] = w.foot_slip_vel_m_s[0]
        data[CONTACT_THIGH] = w.thigh_contacts[0]
        return clock, joints, imu, odom, self.contacts.data()
