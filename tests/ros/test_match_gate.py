"""MatchGate: a node's state subscription waits until its own DDS links are matched."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")
from std_msgs.msg import Header  # noqa: E402

from anymal_ros.match_gate import MatchGate  # noqa: E402
from anymal_ros.qos import reliable_qos  # noqa: E402

pytestmark = pytest.mark.ros


def test_gate_opens_once_when_the_output_gets_its_reader(graph):
    node = graph.node
    pub = node.create_publisher(Header, "/gate/out", reliable_qos(10))
    opened = []
    gate = MatchGate(
        node, [("out readers", pub.get_subscription_count, 1)], lambda: opened.append(1)
    )
    graph.spin_for(0.5)
    assert not gate.is_open and not opened
    assert gate.missing() == ["out readers (0/1)"]
    node.create_subscription(Header, "/gate/out", lambda _m: None, reliable_qos(10))
    assert graph.spin_until(lambda: gate.is_open, 10.0), gate.missing()
    graph.spin_for(0.2)
    assert opened == [1]  # opened exactly once, the polling timer is cancelled


def test_gate_without_required_links_opens_at_once(graph):
    pub = graph.node.create_publisher(Header, "/gate/unread", reliable_qos(10))
    opened = []
    gate = MatchGate(
        graph.node, [("readers", pub.get_subscription_count, 0)], lambda: opened.append(1)
    )
    assert gate.is_open and opened == [1]


def test_gate_waits_settle_s_after_its_links_are_matched(graph):
    opened = []
    gate = MatchGate(graph.node, [], lambda: opened.append(1), settle_s=0.3)
    assert not gate.is_open  # matched at once, but not settled
    assert graph.spin_until(lambda: gate.is_open, 5.0) and opened == [1]


def test_gate_opens_anyway_after_its_timeout(graph):
    pub = graph.node.create_publisher(Header, "/gate/never", reliable_qos(10))
    opened = []
    gate = MatchGate(
        graph.node, [("readers", pub.get_subscription_count, 1)], lambda: opened.append(1),
        timeout_s=0.3, action="starting",
    )  # fmt: skip
    assert not gate.is_open
    assert graph.spin_until(lambda: gate.is_open, 5.0) and opened == [1]
    assert gate.missing() == ["readers (0/1)"]  # opened by the timeout, not by a reader
