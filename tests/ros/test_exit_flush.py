"""A node's last messages reach a reliable reader even when the node exits right after.

spin_node calls flush_publishers before it destroys the node: without it a recorder that is
busy when a node stops loses the node's final sample (seen in CI: hidden_state 101 published,
100 recorded).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("rclpy")
from std_msgs.msg import Header  # noqa: E402

from anymal_ros.qos import reliable_qos  # noqa: E402
from anymal_ros.spin import flush_publishers  # noqa: E402

pytestmark = pytest.mark.ros

READER = textwrap.dedent(
    """
    import rclpy, time
    from std_msgs.msg import Header
    from anymal_ros.qos import reliable_qos
    rclpy.init()
    node = rclpy.create_node("stalled_reader")
    node.create_subscription(Header, "/flush/stalled", lambda _m: None, reliable_qos(1))
    print("ready", flush=True)
    while True:
        time.sleep(1.0)
    """
)


def test_flush_returns_true_once_a_live_reader_has_every_message(graph):
    received: list[int] = []
    pub = graph.node.create_publisher(Header, "/flush/live", reliable_qos(500))
    graph.node.create_subscription(
        Header, "/flush/live", lambda m: received.append(int(m.frame_id)), reliable_qos(500)
    )
    assert graph.spin_until(lambda: pub.get_subscription_count() == 1, 10.0)
    for i in range(300):
        pub.publish(Header(frame_id=str(i)))
    assert flush_publishers(graph.node, timeout_s=5.0)
    graph.node.destroy_publisher(pub)  # the writer is gone: only acknowledged data remains
    assert graph.spin_until(lambda: len(received) == 300, 10.0), len(received)
    assert received == list(range(300))


def test_flush_gives_up_after_its_timeout_when_a_reader_never_acknowledges(graph):
    reader = subprocess.Popen(
        [sys.executable, "-c", READER], env=graph.env, stdout=subprocess.PIPE, text=True
    )
    try:
        assert reader.stdout.readline().strip() == "ready"
        pub = graph.node.create_publisher(Header, "/flush/stalled", reliable_qos(100))
        assert graph.spin_until(lambda: pub.get_subscription_count() == 1, 20.0)
        os.kill(reader.pid, signal.SIGSTOP)  # its DDS threads stop: nothing is acknowledged
        for i in range(50):
            pub.publish(Header(frame_id=str(i)))
        assert not flush_publishers(graph.node, timeout_s=0.5)
    finally:
        os.kill(reader.pid, signal.SIGCONT)
        reader.kill()
        reader.wait(10)
