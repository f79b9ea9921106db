"""The controller as a ROS engineer meets it: teleop QoS, namespaces, parameters, diagnostics.

Two controllers in their own namespaces (/api: TwistStamped, /api_twist: plain Twist), driven
by a fake simulator in the probe node. What is checked: a default-QoS (volatile) publisher
drives the controller and a transient-local one still does, once per message; live parameters
are validated with a reason, start-up ones are read-only; /diagnostics reports counters that
move; a flood of bad input yields a bounded number of log lines.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState

from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import set_stamp
from anymal_sim import constants, lockstep

pytestmark = pytest.mark.ros

NAMES = list(constants.JOINT_NAMES)


class Robot:
    """A fake simulator for one namespaced controller: state + odometry in, targets out."""

    def __init__(self, graph, ns: str) -> None:
        n, self.graph, self.ns = graph.node, graph, ns
        self.targets: list[JointState] = []
        self.js_pub = n.create_publisher(JointState, f"{ns}/joint_states", reliable_qos(1000))
        self.odom_pub = n.create_publisher(Odometry, f"{ns}/odom", reliable_qos(1000))
        n.create_subscription(
            JointState, f"{ns}/joint_targets", self.targets.append, reliable_qos(1000)
        )
        self.step = 0
        self.rng = np.random.default_rng(0)

    def tick(self, nan: bool = False, wait: bool = True) -> int:
        """Publish the state of the next policy tick; wait for its targets."""
        self.step += (-self.step) % constants.DECIMATION
        ns = lockstep.step_stamp_ns(self.step)
        q = constants.DEFAULT_JOINT_POS_RAD + 0.05 * self.rng.standard_normal(12)
        if nan:
            q[0] = np.nan
        js = JointState(name=NAMES, position=q, velocity=np.zeros(12), effort=np.zeros(12))
        set_stamp(js.header.stamp, ns)
        odom = Odometry()
        set_stamp(odom.header.stamp, ns)
        odom.pose.pose.orientation.w = 1.0
        count = len(self.targets)
        self.js_pub.publish(js)
        self.odom_pub.publish(odom)
        self.step += 1
        if wait:
            ok = self.graph.spin_until(lambda: len(self.targets) > count, 30.0)
            assert ok, self.graph.logs()
        return ns


class Diagnostics:
    """The latest /diagnostics status of each node, by fully qualified name."""

    def __init__(self, graph) -> None:
        self.graph = graph
        self.latest: dict[str, dict[str, str]] = {}
        self.count: dict[str, int] = {}
        graph.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 10)

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.latest[status.name] = {kv.key: kv.value for kv in status.values}
            self.count[status.name] = self.count.get(status.name, 0) + 1

    def next(self, name: str, timeout_s: float = 10.0) -> dict[str, str]:
        """Wait for the next report of `name` and return its values."""
        seen = self.count.get(name, 0)
        ok = self.graph.spin_until(lambda: self.count.get(name, 0) > seen, timeout_s)
        assert ok, f"no /diagnostics from {name}: {sorted(self.latest)}\n{self.graph.logs()}"
        return self.latest[name]


@pytest.fixture(scope="module")
def api(graph, untrained_policy):
    common = {"policy_path": str(untrained_policy), "input_timeout_s": 0.2}
    stamped = graph.start_in_namespace("rl2_controller", "ctrl_api", "/api", **common)
    twist = graph.start_in_namespace(
        "rl2_controller", "ctrl_twist", "/api_twist", cmd_vel_stamped=False, **common
    )
    robots = {ns: Robot(graph, ns) for ns in ("/api", "/api_twist")}
    for ns in robots:  # the state is subscribed once our targets reader is matched
        graph.wait_for_subscriber(f"{ns}/joint_states", timeout_s=120.0)
        graph.wait_for_subscriber(f"{ns}/odom", timeout_s=30.0)
    graph.spin_for(0.5)
    return {"robots": robots, "procs": (stamped, twist), "diag": Diagnostics(graph)}


def in_force(api, ns: str) -> str:
    api["robots"][ns].tick()
    return api["diag"].next(f"{ns}/rl2_controller")["cmd_vel_in_force"]


@pytest.mark.parametrize("ns, msg_type", [("/api", TwistStamped), ("/api_twist", Twist)])
def test_a_default_qos_teleop_publisher_drives_the_controller(api, graph, ns, msg_type):
    pub = graph.node.create_publisher(msg_type, f"{ns}/cmd_vel", 10)  # volatile, as teleop
    # It used to match nothing: the controller's only reader was transient-local.
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    msg = msg_type()
    twist = msg.twist if msg_type is TwistStamped else msg
    twist.linear.x, twist.angular.z = 0.3, 0.1
    pub.publish(msg)
    graph.spin_for(0.3)
    assert in_force(api, ns) == "0.300 0.000 0.100"


def test_a_teleop_command_stamped_with_the_wall_clock_applies_at_once(api, graph):
    pub = graph.node.create_publisher(TwistStamped, "/api/cmd_vel", 10)
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    msg = TwistStamped()
    set_stamp(msg.header.stamp, time.time_ns())  # ~1.7e9 s: never, if taken literally
    msg.twist.linear.y = 0.25
    pub.publish(msg)
    graph.spin_for(0.3)
    assert in_force(api, "/api") == "0.000 0.250 0.000"
    assert int(api["diag"].next("/api/rl2_controller")["cmd_vel_far_future"]) == 1


def test_a_transient_local_schedule_still_works_and_counts_once(api, graph):
    before = int(api["diag"].next("/api/rl2_controller")["cmd_vel_received"])
    pub = graph.node.create_publisher(TwistStamped, "/api/cmd_vel", latched_qos(64))
    msg = TwistStamped()
    msg.twist.linear.x, msg.twist.linear.y = -0.2, 0.4
    pub.publish(msg)  # sent before the match: only the latched history brings it
    graph.spin_for(1.0)
    assert in_force(api, "/api") == "-0.200 0.400 0.000"
    after = int(api["diag"].next("/api/rl2_controller")["cmd_vel_received"])
    assert after == before + 1  # read by both subscriptions, applied once
    pub.destroy()


def set_parameter(graph, node: str, name: str, value: object):
    client = graph.node.create_client(SetParameters, f"{node}/set_parameters")
    assert client.wait_for_service(timeout_sec=20.0)
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, list):
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    assert graph.spin_until(future.done, 20.0)
    graph.node.destroy_client(client)
    return future.result().results[0]


def test_bad_live_parameters_are_refused_with_a_reason(api, graph, tmp_path):
    result = set_parameter(graph, "/api/rl2_controller", "input_timeout_s", -5.0)
    assert not result.successful and "input_timeout_s" in result.reason
    assert "must be > 0" in result.reason
    result = set_parameter(graph, "/api/rl2_controller", "policy_path", str(tmp_path / "other"))
    assert not result.successful and "read-only" in result.reason
    result = set_parameter(graph, "/api/rl2_controller", "cmd_limits", [0.1, 0.1])
    assert not result.successful and "3 values" in result.reason


def test_a_valid_live_parameter_change_takes_effect(api, graph):
    assert set_parameter(graph, "/api/rl2_controller", "input_timeout_s", 0.3).successful
    assert set_parameter(graph, "/api/rl2_controller", "cmd_limits", [0.1, 0.1, 0.1]).successful
    pub = graph.node.create_publisher(TwistStamped, "/api/cmd_vel", 10)
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    msg = TwistStamped()
    msg.twist.linear.x = 0.8
    pub.publish(msg)
    graph.spin_for(0.3)
    assert in_force(api, "/api") == "0.100 0.000 0.000"  # clipped to the new limit


def test_diagnostics_report_counters_that_move(api):
    robot, diag = api["robots"]["/api"], api["diag"]
    first = diag.next("/api/rl2_controller")
    for _ in range(5):
        robot.tick()
    second = diag.next("/api/rl2_controller")
    assert int(second["ticks"]) >= int(first["ticks"]) + 5
    assert second["inputs.safe_state"] == "False" and float(second["tick_ms_p99"]) > 0


def test_a_flood_of_bad_input_logs_a_bounded_number_of_lines(api, graph):
    robot = api["robots"]["/api_twist"]
    start = len(robot.targets)
    # Flapping input: each bad tick was a new "episode of trouble". Each tick waits for its
    # targets, as the lockstep sim does: published back to back without waiting, some ticks
    # were left unanswered under load (fewer than 300 targets in 60 s), so the count depended on
    # the machine rather than on the logging under test.
    for _ in range(150):
        robot.tick(nan=True)
        robot.tick()
    assert len(robot.targets) == start + 300
    stamped = api["robots"]["/api"]
    for _ in range(3):  # a tick later than 200 us: every late stamp below is a valid sim time
        last_tick_ns = stamped.tick()
    before = int(api["diag"].next("/api/rl2_controller")["late_cmd_vel"])
    pub = graph.node.create_publisher(TwistStamped, "/api/cmd_vel", reliable_qos(1000))
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
    for i in range(200):  # commands valid from a tick that already ran: each one is late
        msg = TwistStamped()
        set_stamp(msg.header.stamp, last_tick_ns - i * 1000)
        pub.publish(msg)
    graph.spin_for(1.0)
    stamped.tick()
    values = api["diag"].next("/api/rl2_controller")
    assert int(values["late_cmd_vel"]) - before >= 199, values  # i = 0 is due at the tick itself
    twist_values = api["diag"].next("/api_twist/rl2_controller")
    assert int(twist_values["inputs.episodes"]) >= 150  # every one of them was counted ...
    flapping = (graph.log_dir / "ctrl_twist.log").read_text().splitlines()
    flapping = [line for line in flapping if "controller inputs" in line]
    late = (graph.log_dir / "ctrl_api.log").read_text().splitlines()
    late = [line for line in late if "arrived after the tick" in line]
    assert 1 <= len(flapping) <= 4, "\n".join(flapping[:10])  # ... but logged a few times
    assert 1 <= len(late) <= 2, "\n".join(late[:10])
