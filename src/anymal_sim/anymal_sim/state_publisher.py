"""`anymal_state_publisher`: robot_description, /tf and /tf_static, so RViz and Foxglove draw
the robot live (like robot_state_publisher, with the URDF generated from our MJCF).

Publishes `robot_description` (std_msgs/String, transient-local) once; `/tf_static` with the
fixed frames (imu_link, the four feet) once; and on `/tf` the odom -> base transform of every
odometry message plus the twelve joint frames of every joint-state message, at most
`max_rate_hz` per stream (sim time, by message stamps; the 200 Hz state is more than a viewer
needs). The forward kinematics is `anymal_sim.urdf` (the frames of the URDF it publishes).

/tf needs the tf2_msgs message package, which every ROS 2 install has but the PyPI-only setup
of this repository does not: without it the node publishes robot_description only and says so
once. `python -m anymal_bringup.tf_bag BAG` then adds /tf, /tf_static and robot_description to
a recorded bag for Foxglove (docs/VISUALIZATION.md).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from anymal_ros.params import declare_params
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.spin import spin_node
from anymal_ros.stamps import stamp_ns
from anymal_sim import urdf

try:
    from tf2_msgs.msg import TFMessage
except ImportError:  # PyPI-only setup: no tf2_msgs wheel exists
    TFMessage = None

PARAMS = {
    "joint_states_topic": ("joint_states", "sensor_msgs/JointState input"),
    "odom_topic": ("odom", "nav_msgs/Odometry input (frame odom, child base)"),
    "robot_description_topic": ("robot_description", "URDF output (transient-local)"),
    "tf_topic": ("/tf", "tf2 dynamic transforms (global by tf2 convention)"),
    "tf_static_topic": ("/tf_static", "tf2 static transforms (transient-local)"),
    "max_rate_hz": (50.0, "most /tf updates per second of sim time, per input stream"),
    "qos_depth": (100, "input subscription depth"),
}


def transform_msg(
    stamp: object, parent: str, child: str, xyz: np.ndarray, quat_wxyz: np.ndarray
) -> TransformStamped:
    """One geometry_msgs/TransformStamped (quaternion reordered to ROS x, y, z, w)."""
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id, t.child_frame_id = parent, child
    tr, r = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in xyz)
    r.w, r.x, r.y, r.z = (float(v) for v in quat_wxyz)
    return t


class StatePublisher(Node):
    """Joint states + odometry in, robot_description and TF out."""

    def __init__(self) -> None:
        super().__init__("anymal_state_publisher")
        p = declare_params(self, PARAMS)
        self.joints = urdf.link_tree()
        self.min_period_ns = int(1e9 / p.max_rate_hz) if p.max_rate_hz > 0 else 0
        self._last_ns = {"joints": -(2**62), "odom": -(2**62)}
        self.published = {"robot_description": 0, "tf": 0, "tf_static": 0}
        self.description_pub = self.create_publisher(
            String, p.robot_description_topic, latched_qos(1)
        )
        self.description_pub.publish(String(data=urdf.urdf_xml()))
        self.published["robot_description"] += 1
        self.tf_pub = None
        if TFMessage is None:
            self.get_logger().warning(
                "tf2_msgs is not installed: publishing robot_description only, no /tf "
                "(PyPI-only setup; python -m anymal_bringup.tf_bag BAG adds /tf to a bag)"
            )
            return
        self.tf_pub = self.create_publisher(TFMessage, p.tf_topic, reliable_qos(100))
        static_pub = self.create_publisher(TFMessage, p.tf_static_topic, latched_qos(1))
        stamp = self.get_clock().now().to_msg()
        rows = urdf.tf_rows(self.joints, {}, kinds=("fixed",))
        static_pub.publish(TFMessage(transforms=[transform_msg(stamp, *r) for r in rows]))
        self.published["tf_static"] += 1
        self._static_pub = static_pub
        qos = reliable_qos(p.qos_depth)
        self.create_subscription(JointState, p.joint_states_topic, self._on_joints, qos)
        self.create_subscription(Odometry, p.odom_topic, self._on_odom, qos)

    def _due(self, stream: str, stamp: object) -> bool:
        ns = stamp_ns(stamp)
        if ns - self._last_ns[stream] < self.min_period_ns and ns >= self._last_ns[stream]:
            return False
        self._last_ns[stream] = ns
        return True

    def _on_joints(self, msg: JointState) -> None:
        if not self._due("joints", msg.header.stamp):
            return
        q = dict(zip(msg.name, msg.position))
        rows = urdf.tf_rows(self.joints, q)
        self.tf_pub.publish(
            TFMessage(transforms=[transform_msg(msg.header.stamp, *r) for r in rows])
        )
        self.published["tf"] += 1

    def _on_odom(self, msg: Odometry) -> None:
        if not self._due("odom", msg.header.stamp):
            return
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        t = transform_msg(
            msg.header.stamp, msg.header.frame_id or "odom", msg.child_frame_id or "base",
            (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
        )  # fmt: skip
        self.tf_pub.publish(TFMessage(transforms=[t]))
        self.published["tf"] += 1

    def stats(self) -> dict[str, object]:
        return {"published": dict(self.published)}


def main(args: list[str] | None = None) -> int:
    return spin_node(StatePublisher, args)


if __name__ == "__main__":
    raise SystemExit(main())
