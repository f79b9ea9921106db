"""The zero-copy CDR readers equal rclpy's own deserialization, and refuse foreign bytes."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from anymal_ros.cdr import JointStateView, name_key, odometry_fields  # noqa: E402
from anymal_ros.input_validation import InputError  # noqa: E402
from anymal_sim import constants  # noqa: E402

KNOWN = (name_key(constants.JOINT_NAMES), tuple(constants.JOINT_NAMES))


@pytest.mark.parametrize("seed", range(6))
def test_joint_state_view_matches_rclpy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 15))
    names = [("j" * int(rng.integers(1, 9))) + str(i) for i in range(n)]
    if seed == 0:
        names, n = list(constants.JOINT_NAMES), 12
    msg = JointState(name=names)
    msg.header.frame_id = "f" * int(rng.integers(0, 7))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 1e6)), 123456789
    sizes = rng.integers(0, n + 1, 3) if seed % 2 else [n, n, n]
    msg.position, msg.velocity, msg.effort = (rng.standard_normal(int(k)) for k in sizes)
    view = JointStateView(bytes(serialize_message(msg)), KNOWN)
    assert view.stamp_ns == msg.header.stamp.sec * 10**9 + 123456789
    assert list(view.names) == names
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(view, field), np.asarray(getattr(msg, field)))
    assert (view.names is KNOWN[1]) == (seed == 0)  # the fast path skips decoding


@pytest.mark.parametrize("frame_id", ["", "b", "base", "a_longer_frame_id"])
def test_the_cached_layout_of_the_usual_joint_state_matches_rclpy(frame_id):
    rng = np.random.default_rng(len(frame_id))
    arrays = [rng.standard_normal(12) for _ in range(3)]
    msg = JointState(name=list(constants.JOINT_NAMES), position=arrays[0], velocity=arrays[1])
    msg.effort = arrays[2]
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 25_000_000
    data = bytes(serialize_message(msg))
    for _ in range(2):  # the second read uses the cached layout
        view = JointStateView(data, KNOWN)
        assert view.stamp_ns == 7_025_000_000 and view.names is KNOWN[1]
        for got, want in zip((view.position, view.velocity, view.effort), arrays):
            np.testing.assert_array_equal(got, want)
    renamed = JointState(name=["X", *constants.JOINT_NAMES[1:]], position=arrays[0])
    renamed.velocity, renamed.effort = arrays[1], arrays[2]
    view = JointStateView(bytes(serialize_message(renamed)), KNOWN)  # not the usual names
    assert list(view.names) == ["X", *constants.JOINT_NAMES[1:]]
    with pytest.raises(InputError):
        JointStateView(data[:-8], KNOWN)  # truncated: the slow path refuses it


@pytest.mark.parametrize("frames", [("", ""), ("odom", "base"), ("world_frame", "b")])
def test_odometry_fields_match_rclpy(frames):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 5_000_000
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = 1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.9
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = 0.0, 1.0, 2.0
    t.angular.x, t.angular.y, t.angular.z = 3.0, 4.0, 5.0
    msg.pose.covariance = np.full(36, 7.0)
    stamp, pose, lin, ang = odometry_fields(bytes(serialize_message(msg)))
    assert stamp == 12_005_000_000
    np.testing.assert_array_equal(pose, [1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.9])
    np.testing.assert_array_equal(lin, [0, 1, 2])
    np.testing.assert_array_equal(ang, [3, 4, 5])


@pytest.mark.parametrize("cut", [1, 9, 40])
def test_truncated_or_foreign_bytes_are_input_errors(cut):
    ones = np.ones(12)
    msg = JointState(name=list(constants.JOINT_NAMES), position=ones, velocity=ones, effort=ones)
    data = bytes(serialize_message(msg))
    with pytest.raises(InputError):
        JointStateView(data[:-cut] if cut < 40 else data[:cut])
    with pytest.raises(InputError):
        JointStateView(b"\x01\x00" + data[2:])  # big-endian encapsulation
    odom = bytes(serialize_message(Odometry()))
    with pytest.raises(InputError):
        odometry_fields(odom[: -cut * 8])
