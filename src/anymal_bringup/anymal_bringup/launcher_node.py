"""The launcher's own node in a slip-test run: recorder, /cmd_vel player, start client."""

from __future__ import annotations

import time
from pathlib import Path

from geometry_msgs.msg import TwistStamped
from rclpy.node import Node
from std_srvs.srv import Trigger

from anymal_bringup.launcher import NODES
from anymal_bringup.recorder import BagRecorder
from anymal_bringup.scenario import Scenario
from anymal_ros.qos import latched_qos
from anymal_ros.stamps import set_stamp
from anymal_sim import lockstep

LAUNCHER_NODE = "slip_test"  # its ROS name (the graph's, docs/ROS.md)
OWN_NODES = (*(name for name, _exe, _cfg in NODES.values()), LAUNCHER_NODE)
FLUSH_EVERY_S = 1.0  # wall time between MCAP chunk flushes (what a SIGKILL can lose)


class LauncherNode(Node):
    """The launcher's own node: bag recorder, /cmd_vel player and the sim's start client."""

    def __init__(
        self, scenario: Scenario, bag_path: Path, lead_s: float = lockstep.SCHEDULE_LEAD_S
    ) -> None:
        super().__init__(LAUNCHER_NODE)
        self.scenario = scenario
        self.lead_ns = lockstep.seconds_to_ns(lead_s)
        self.recorder = BagRecorder(self, bag_path, on_clock=self._on_clock, own_nodes=OWN_NODES)
        self._flushed_at = time.monotonic()
        self.cmd_pub = self.create_publisher(TwistStamped, "/cmd_vel", latched_qos(1000))
        self.cmd_published = 0
        self._next_cmd = 0
        self.start_client = self.create_client(Trigger, "/anymal_sim/start")
        self._on_clock(0)

    def _on_clock(self, clock_ns: int) -> None:
        rows = self.scenario.cmd_vel
        while self._next_cmd < len(rows):
            t_s, vx, vy, wz = rows[self._next_cmd]
            t_ns = lockstep.seconds_to_ns(t_s)
            if t_ns - self.lead_ns > clock_ns:
                return
            msg = TwistStamped()
            set_stamp(msg.header.stamp, t_ns)
            msg.header.frame_id = "base"
            msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = vx, vy, wz
            self.cmd_pub.publish(msg)
            self.cmd_published += 1
            self._next_cmd += 1

    def poll(self, discover: bool = True, foreign: bool = True) -> None:
        """Between spins: pick up new topics, and flush the bag once per FLUSH_EVERY_S.

        `foreign=False` until the graph is up: the project's topics get the project's types.
        """
        if discover:
            self.recorder.discover(foreign=foreign)
        now = time.monotonic()
        if now - self._flushed_at >= FLUSH_EVERY_S:
            self.recorder.flush()
            self._flushed_at = now
