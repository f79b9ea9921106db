"""Hostile participants in the domain: the slip test still completes with an honest bag.

While a 2 s slip test runs, a foreign node publishes JointStates with negative, huge and
malformed stamps (on the project's /joint_states and on its own topic), JointStates with 6
joints, a type the bag's type store does not know (nav_msgs/msg/Goals), another type on a
project topic, and forged /anymal_sim/reset_event headers. The run must complete, the bag must
open with rosbags, and the integrity line must say what happened: nothing missing, but not an
exact match (foreign messages on project topics).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import zlib

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

pytestmark = [pytest.mark.ros, pytest.mark.slow]

rclpy = pytest.importorskip("rclpy")

WALL_LIMIT_S = 60.0
JOINTS_6 = [f"j{i}" for i in range(6)]


class Fuzzer:
    """A foreign node ("fuzzer") in the run's domain."""

    def __init__(self, domain: int) -> None:
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Goals
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header, String

        from anymal_ros.qos import latched_qos
        from anymal_sim import constants

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("fuzzer", context=self.context)
        self.JointState, self.Goals, self.Header, self.String = JointState, Goals, Header, String
        self.joints = list(constants.JOINT_NAMES)
        self.pubs = {
            "states": self.node.create_publisher(JointState, "/joint_states", 10),
            "own": self.node.create_publisher(JointState, "/fuzz/joint_states", 10),
            "goals": self.node.create_publisher(Goals, "/fuzz/goals", 10),
            "other_type": self.node.create_publisher(String, "/odom", 10),
            "reset": self.node.create_publisher(
                Header, "/anymal_sim/reset_event", latched_qos(10)
            ),
            "cmd": self.node.create_publisher(TwistStamped, "/fuzz/cmd_vel", 10),
        }
        self.sent = dict.fromkeys(self.pubs, 0)

    def _state(self, sec: int, nanosec: int, names: list[str]) -> object:
        msg = self.JointState(name=names, position=[0.0] * len(names))
        msg.velocity, msg.effort = [0.0] * len(names), [0.0] * len(names)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        return msg

    def burst(self, i: int) -> None:
        stamps = [(-1, 0), (2**31 - 1, 999_999_999), (-(2**31), 5), (1, 1_000_000)]
        sec, nsec = stamps[i % len(stamps)]
        self._publish("states", self._state(0, 0, JOINTS_6))
        self._publish("own", self._state(sec, nsec, self.joints))
        self._publish("goals", self.Goals())
        self._publish("other_type", self.String(data="not odometry"))
        reset = self.Header(frame_id="fall")
        reset.stamp.sec, reset.stamp.nanosec = stamps[(i + 1) % len(stamps)]
        self._publish("reset", reset)

    def _publish(self, key: str, msg: object) -> None:
        self.pubs[key].publish(msg)
        self.sent[key] += 1

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def test_slip_test_survives_hostile_publishers_and_reports_honestly(
    tmp_path, untrained_policy, monkeypatch
):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = 10 + (os.getpid() * 31 + zlib.crc32(b"test_recorder_fuzz")) % 90
    out = tmp_path / "run"
    cmd = [
        sys.executable, "-m", "anymal_bringup.slip_run", "--duration", "2", "--no-plot",
        "--policy", str(untrained_policy), "--actuator", "ideal_pd", "--out", str(out),
        "--domain-id", str(domain), "--startup-timeout", "40", "--json",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    fuzzer = Fuzzer(domain)
    start, i = time.monotonic(), 0
    try:
        while proc.poll() is None and time.monotonic() - start < WALL_LIMIT_S:
            fuzzer.burst(i)
            i += 1
            time.sleep(0.1)
    finally:
        fuzzer.close()
        if proc.poll() is None:
            proc.kill()
    text = proc.communicate(timeout=30)[0].decode(errors="replace")
    assert proc.returncode == 0, text[-5000:]
    result = json.loads(text.strip().splitlines()[-1])
    assert result["status"] == "completed"
    assert (out / "summary.json").is_file() and (out / "bag" / "metadata.yaml").is_file()

    rec = result["recorder"]
    assert rec["bad_stamps"].get("/fuzz/joint_states", 0) >= 1, rec
    assert rec["skipped_types"].get("/fuzz/goals") == ["nav_msgs/msg/Goals"], rec
    assert "/fuzz/goals" not in result["recorded"]
    assert rec["foreign_publishers"].get("/joint_states") == ["/fuzzer"], rec

    check = result["integrity"]
    assert check["ok"] and not check["exact"] and check["missing"] == {}, check
    assert 1 <= check["extra"].get("/joint_states", 0) <= 2 * fuzzer.sent["states"], check
    for topic, n in check["published"].items():  # exact wherever nobody else published
        if topic not in check["foreign_publishers"]:
            assert check["recorded"][topic] == n, (topic, check)
    assert "recorded == published: not exact (nothing missing" in text

    summary = result["summary"]
    stats = json.loads((out / "summary.json").read_text())["node_stats"]
    counters = stats["anymal_sim"]["counters"]
    real_falls = counters["falls"] + counters["diverged"]
    assert summary["falls"] == real_falls  # forged "fall" headers (no sim time) never count
    assert summary["skipped"].get("/joint_states", 0) >= 1, summary["skipped"]
    assert summary["policy_steps"] >= 90  # 2 s at 50 Hz, minus the first and last tick

    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([out / "bag"], default_typestore=ts) as reader:
        project = [c for c in reader.connections if not c.topic.startswith("/fuzz")]
        n = sum(1 for _ in reader.messages(connections=project))
    assert n == sum(c.msgcount for c in project) > 0
