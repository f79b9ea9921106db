"""`python -m anymal_bringup.tf_bag BAG`: the robot's TF and URDF for a recorded bag.

Writes `<bag dir>/tf_bag/` (rosbag2, MCAP) with `/robot_description` (transient-local),
`/tf_static` (imu_link, feet) and `/tf` (odom -> base from the odometry, the joint frames from
the joint states, `rate_hz` per second of sim time), computed exactly as
`anymal_state_publisher` does. Open both bags together in Foxglove (or play both) to see the
robot walk. This is the path for the PyPI-only setup, which has no tf2_msgs Python package
for the live node; rosbags serializes TFMessage itself.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from anymal_bringup import bag_data
from anymal_bringup.video import odom_orientation, require_video_topics
from anymal_sim import constants, urdf

TF_BAG_NAME = "tf_bag"
TF_RATE_HZ = 50.0


def _latched() -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL, deadline=zero, lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )  # fmt: skip


def write_tf_bag(
    bag: str | Path,
    out: str | Path | None = None,
    data: bag_data.BagData | None = None,
    rate_hz: float = TF_RATE_HZ,
) -> Path:
    """Write the TF/URDF companion bag of `bag` and return its directory."""
    bag = Path(bag)
    data = data if data is not None else bag_data.read_bag(bag)
    require_video_topics(data)  # the same two topics: joint states and odometry
    odom_ns, quat = odom_orientation(bag, data)
    out = Path(out) if out is not None else bag.parent / TF_BAG_NAME
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    joints = urdf.link_tree()

    def tf_msg(ns: int, rows: list) -> object:
        stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        out_rows = []
        for parent, child, xyz, q in rows:
            out_rows.append(
                T["geometry_msgs/msg/TransformStamped"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=parent),
                    child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=T["geometry_msgs/msg/Vector3"](*map(float, xyz)),
                        rotation=T["geometry_msgs/msg/Quaternion"](
                            x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0])
                        ),
                    ),
                )
            )
        return T["tf2_msgs/msg/TFMessage"](transforms=out_rows)

    t0 = int(min(data.state_ns[0], odom_ns[0]))
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        desc = w.add_connection(
            "/robot_description", "std_msgs/msg/String", typestore=ts,
            offered_qos_profiles=[_latched()],
        )  # fmt: skip
        static = w.add_connection(
            "/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts,
            offered_qos_profiles=[_latched()],
        )  # fmt: skip
        tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)

        def put(conn: object, ns: int, msg: object) -> None:
            w.write(conn, ns, bytes(ts.serialize_cdr(msg, msg.__msgtype__)))

        put(desc, t0, T["std_msgs/msg/String"](data=urdf.urdf_xml()))
        put(static, t0, tf_msg(t0, urdf.tf_rows(joints, {}, kinds=("fixed",))))
        period = int(1e9 / rate_hz)
        times = np.arange(t0, int(max(data.state_ns[-1], odom_ns[-1])) + 1, period)
        si = np.clip(np.searchsorted(data.state_ns, times, side="right") - 1, 0, None)
        oi = np.clip(np.searchsorted(odom_ns, times, side="right") - 1, 0, None)
        for t_ns, i, j in zip(times, si, oi):
            base = ("odom", constants.BASE_BODY, data.pos_w[j], quat[j])
            q = dict(zip(constants.JOINT_NAMES, data.q[i]))
            put(tf, int(t_ns), tf_msg(int(data.state_ns[i]), urdf.tf_rows(joints, q)))
            put(tf, int(t_ns), tf_msg(int(odom_ns[j]), [base]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="anymal_tf_bag", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--rate", type=float, default=TF_RATE_HZ, help="/tf per sim second")
    a = ap.parse_args(argv)
    try:
        print(write_tf_bag(a.bag, a.out, rate_hz=a.rate))
    except (OSError, ValueError) as exc:
        print(f"anymal_tf_bag: {a.bag}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
