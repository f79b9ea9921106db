"""`anymal_state_publisher` as a real node: latched robot_description, and /tf from a state."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from anymal_ros.qos import latched_qos, reliable_qos
from anymal_sim import constants, urdf

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def publisher(graph):
    log = open(graph.log_dir / "state_publisher.log", "wb")
    proc = subprocess.Popen(
        [sys.executable, "-m", "anymal_sim.state_publisher"],
        env=graph.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    proc.log_path = graph.log_dir / "state_publisher.log"
    graph.procs.append(proc)
    graph.wait_for_topic("/robot_description")
    yield proc
    assert graph.stop(proc) == 0


def test_robot_description_is_latched_and_is_the_generated_urdf(graph, publisher):
    got = []
    sub = graph.node.create_subscription(
        String, "robot_description", lambda m: got.append(m.data), latched_qos(1)
    )
    assert graph.spin_until(lambda: got, 30.0), graph.logs()
    graph.node.destroy_subscription(sub)
    assert got[0] == urdf.urdf_xml()


def test_one_state_gives_a_complete_tf_tree(graph, publisher):
    tf2 = pytest.importorskip(
        "tf2_msgs.msg", reason="tf2_msgs is not installed (PyPI-only setup: no /tf published)"
    )
    frames = {}

    def on_tf(msg):
        for t in msg.transforms:
            frames[t.child_frame_id] = t.header.frame_id

    graph.node.create_subscription(tf2.TFMessage, "/tf", on_tf, reliable_qos(100))
    graph.node.create_subscription(tf2.TFMessage, "/tf_static", on_tf, latched_qos(1))
    js_pub = graph.node.create_publisher(JointState, "joint_states", reliable_qos(10))
    od_pub = graph.node.create_publisher(Odometry, "odom", reliable_qos(10))
    graph.wait_for_subscriber("/joint_states")
    graph.wait_for_subscriber("/odom")
    js = JointState(
        name=list(constants.JOINT_NAMES), position=list(constants.DEFAULT_JOINT_POS_RAD)
    )
    js.velocity, js.effort = [0.0] * 12, [0.0] * 12
    od = Odometry()
    od.header.frame_id, od.child_frame_id = "odom", constants.BASE_BODY
    od.pose.pose.position.z, od.pose.pose.orientation.w = 0.55, 1.0
    js_pub.publish(js)
    od_pub.publish(od)
    want = {j.child for j in urdf.link_tree()} | {constants.BASE_BODY}
    assert graph.spin_until(lambda: want <= set(frames), 30.0), (sorted(frames), graph.logs())
    assert frames[constants.BASE_BODY] == "odom"
    assert np.all([frames[f"{leg}_FOOT"] == f"{leg}_SHANK" for leg in constants.LEG_NAMES])
