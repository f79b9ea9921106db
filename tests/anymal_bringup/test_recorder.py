"""BagRecorder callbacks under hostile input, and the integrity line (no ROS graph needed)."""

from __future__ import annotations

import struct

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_bringup import integrity
from anymal_bringup.recorder import BagRecorder, stamp_ns

TS = get_typestore(Stores.ROS2_JAZZY)


class _Logger:
    def warning(self, _text: str) -> None: ...

    def error(self, _text: str) -> None: ...


class _Node:
    """What BagRecorder needs of a node when no topic is discovered."""

    def get_logger(self) -> _Logger:
        return _Logger()

    def get_topic_names_and_types(self) -> list:
        return []


def _state(sec: int, nanosec: int) -> bytes:
    msg = TS.types["sensor_msgs/msg/JointState"](
        header=TS.types["std_msgs/msg/Header"](
            stamp=TS.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
        ),
        name=["a"], position=np.zeros(1), velocity=np.zeros(1), effort=np.zeros(1),
    )  # fmt: skip
    raw = bytearray(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    struct.pack_into("<iI", raw, 4, sec, nanosec)  # a stamp the serializer would refuse
    return bytes(raw)


def test_bad_header_stamps_are_recorded_at_the_clock_and_counted(tmp_path):
    rec = BagRecorder(_Node(), tmp_path / "bag")
    conn = rec.writer.add_connection("/js", "sensor_msgs/msg/JointState", typestore=TS)
    rec.counts["/js"] = 0
    on_sample = rec._callback("/js", conn, stamped=True)
    rec.clock_ns = 7_000_000
    for sec, nsec in ((-1, 0), (-(2**31), 5), (3, 2_000_000_000), (2, 5_000_000)):
        on_sample(_state(sec, nsec))  # -1 used to raise OverflowError and end the run
    on_sample(b"\x00\x01")  # too short to hold a stamp
    rec.close()
    assert rec.bad_stamps == {"/js": 4} and rec.counts["/js"] == 5
    with AnyReader([tmp_path / "bag"], default_typestore=TS) as reader:
        stamps = [t for _c, t, _raw in reader.messages()]
    assert sorted(stamps) == [7_000_000] * 4 + [2_005_000_000]


def test_stamp_ns_accepts_only_valid_bag_times():
    assert stamp_ns(_state(1, 5)) == 1_000_000_005
    assert stamp_ns(_state(2**31 - 1, 999_999_999)) == (2**31 - 1) * 10**9 + 999_999_999
    assert stamp_ns(_state(-1, 0)) is None and stamp_ns(_state(0, 10**9)) is None


def test_integrity_counts_only_the_projects_type_and_never_goes_negative():
    published = {"/joint_states": 10, "/odom": 10, "/cmd_vel": 2}
    types = {
        "/joint_states": {"sensor_msgs/msg/JointState": 13},  # 3 from another publisher
        "/odom": {"nav_msgs/msg/Odometry": 10, "std_msgs/msg/String": 50},
        "/cmd_vel": {"geometry_msgs/msg/TwistStamped": 2},
    }
    own = {"/joint_states": "sensor_msgs/msg/JointState", "/odom": "nav_msgs/msg/Odometry"}
    check = integrity.check(published, types, own, {"/joint_states": ["/x"], "/other": ["/x"]})
    assert check["ok"] and not check["exact"] and check["missing"] == {}
    assert check["extra"] == {"/joint_states": 3} and check["recorded"]["/odom"] == 10
    assert check["foreign_publishers"] == {"/joint_states": ["/x"]}
    assert integrity.line(check).startswith("recorded == published: not exact")
    types["/odom"]["nav_msgs/msg/Odometry"] = 9
    lost = integrity.check(published, types, own, {})
    assert not lost["ok"] and lost["missing"] == {"/odom": 1}
    assert integrity.line(lost).startswith("recorded == published: False")
    clean = integrity.check({"/cmd_vel": 2}, types, own, {})
    assert integrity.line(clean) == "recorded == published: True"


def test_integrity_is_false_when_the_bag_cannot_be_read():
    check = integrity.check({"/odom": 1}, None, {}, {}, "index 6 is out of bounds")
    assert not check["ok"]
    assert integrity.line(check) == (
        "recorded == published: False (cannot check: index 6 is out of bounds)"
    )


def test_an_unreadable_bag_makes_the_slip_test_report_false_not_true(tmp_path):
    import argparse

    from anymal_bringup.launcher import Launcher
    from anymal_bringup.scenario import Scenario
    from anymal_bringup.slip_session import SlipRun

    args = argparse.Namespace(mode="lockstep", no_plot=True)
    run = SlipRun(Scenario(), tmp_path, args)  # no bag was ever written
    result = run._report("completed", {}, 2, Launcher(tmp_path / "logs", 50), 1.0)
    assert "cannot read the bag" in result["error"] and not result["integrity"]["ok"]
    assert integrity.line(result["integrity"]).startswith("recorded == published: False")
