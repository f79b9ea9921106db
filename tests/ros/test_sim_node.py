"""anymal_sim alone: topics and rates in sim time, lockstep on torques, safe hold, friction."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, Header, String
from std_srvs.srv import Trigger

from anymal_ros.input_validation import reset_frame_id, reset_reason
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import set_stamp, stamp_ns
from anymal_sim import constants, lockstep

pytestmark = pytest.mark.ros

NAMES = list(constants.JOINT_NAMES)


def hold_torque(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    tau = (
        constants.PD_KP_NM_PER_RAD * (constants.DEFAULT_JOINT_POS_RAD - q)
        - constants.PD_KD_NM_S_PER_RAD * qd
    )
    return np.clip(tau, -constants.TORQUE_LIMIT_NM, constants.TORQUE_LIMIT_NM)


class Responder:
    """Plays the actuator node: answers each joint state with a torque message."""

    def __init__(self, graph) -> None:
        n = graph.node
        self.graph = graph
        self.states: list[JointState] = []
        self.clock: list[int] = []
        self.counts = {"imu": 0, "odom": 0, "contacts": 0}
        self.odom: list[Odometry] = []
        self.applied: list[np.ndarray] = []
        self.resets: list[Header] = []
        self.mode = "hold"
        self.torque = np.zeros(12)
        self.pub = n.create_publisher(JointState, "/joint_torques", reliable_qos(100))
        self.friction_pub = n.create_publisher(Float64MultiArray, "/friction", latched_qos(10))
        hot = reliable_qos(1000)
        n.create_subscription(JointState, "/joint_states", self._on_state, hot)
        n.create_subscription(Clock, "/clock", lambda m: self.clock.append(stamp_ns(m.clock)), hot)
        n.create_subscription(Imu, "/imu", lambda m: self._count("imu"), hot)
        n.create_subscription(Odometry, "/odom", self._on_odom, hot)
        n.create_subscription(
            Float64MultiArray, "/contacts", lambda m: self._count("contacts"), hot
        )
        n.create_subscription(
            Float64MultiArray,
            "/anymal_sim/applied_friction",
            lambda m: self.applied.append(np.asarray(m.data)),
            latched_qos(10),
        )
        n.create_subscription(
            Header, "/anymal_sim/reset_event", self.resets.append, latched_qos(10)
        )
        self.session: list[str] = []
        n.create_subscription(
            String, "/anymal_sim/session", lambda m: self.session.append(m.data), latched_qos(1)
        )
        self.reset_client = n.create_client(Trigger, "/anymal_sim/reset")

    def _count(self, key: str) -> None:
        self.counts[key] += 1

    def _on_odom(self, msg: Odometry) -> None:
        self.counts["odom"] += 1
        self.odom.append(msg)

    def _on_state(self, msg: JointState) -> None:
        self.states.append(msg)
        q, qd = np.asarray(msg.position), np.asarray(msg.velocity)
        out = JointState(name=NAMES)
        out.header.stamp = msg.header.stamp
        mode = self.mode
        if mode == "none":
            return
        tau = hold_torque(q, qd) if mode == "hold" else self.torque.copy()
        if mode == "nan":
            tau[3] = np.nan
        elif mode == "inf":
            tau[0] = np.inf
        elif mode == "short":
            tau = tau[:11]
        elif mode == "absurd":
            tau[5] = 1e7
        elif mode == "unknown_names":
            out.name = [*NAMES[:11], "XX_KFE"]
        elif mode == "stale":
            set_stamp(
                out.header.stamp, max(stamp_ns(msg.header.stamp) - lockstep.PHYSICS_DT_NS, 0)
            )
        elif mode == "reordered":
            out.name = NAMES[::-1]
            tau = tau[::-1].copy()
        out.position, out.velocity, out.effort = q, qd, tau
        self.pub.publish(out)

    def steps(self, n: int, timeout_s: float = 60.0) -> list[JointState]:
        start = len(self.states)
        ok = self.graph.spin_until(lambda: len(self.states) >= start + n, timeout_s)
        assert ok, f"sim produced {len(self.states) - start}/{n} states\n{self.graph.logs()}"
        return self.states[start : start + n]


@pytest.fixture(scope="module")
def sim(graph, tmp_path_factory):
    stats = tmp_path_factory.mktemp("sim") / "stats.json"
    responder = Responder(graph)
    proc = graph.start(
        "anymal_sim", "anymal_sim", lockstep_timeout_s=0.1, first_step_timeout_s=5.0,
        stats_file=str(stats), settle_s=0.5,
    )  # fmt: skip
    graph.wait_for_topic("/joint_states")
    responder.steps(10, timeout_s=90.0)
    yield responder, proc, stats


def test_publishes_every_topic_in_sim_time_with_joint_names(sim):
    r, _, _ = sim
    states = r.steps(40)
    stamps = np.array([stamp_ns(m.header.stamp) for m in states])
    np.testing.assert_array_equal(np.diff(stamps), lockstep.PHYSICS_DT_NS)  # 200 Hz of sim time
    assert all(list(m.name) == NAMES for m in states)
    assert all(len(m.position) == len(m.velocity) == len(m.effort) == 12 for m in states)
    total = len(r.states)
    assert r.counts["odom"] >= total - 2 and r.counts["imu"] >= total - 2
    assert r.counts["contacts"] >= total - 2
    clocks = np.array(r.clock)
    assert clocks.size >= total // 4 - 2 and np.all(clocks % lockstep.POLICY_DT_NS == 0)
    odom = r.odom[-1]
    assert odom.header.frame_id == "odom" and odom.child_frame_id == constants.BASE_BODY
    assert odom.header.stamp == r.odom[-1].header.stamp


def test_sim_applies_the_torques_it_receives(sim):
    r, _, _ = sim
    r.mode = "hold"
    r.steps(20)
    r.torque = hold_torque(np.asarray(r.states[-1].position), np.zeros(12))
    r.torque[NAMES.index("LF_KFE")] = 60.0
    r.mode = "const"
    states = r.steps(12)
    # joint_states.effort reports the torque applied during the last step: ours.
    np.testing.assert_allclose(np.asarray(states[-1].effort), r.torque, atol=1e-9)
    kfe = NAMES.index("LF_KFE")
    assert states[-1].velocity[kfe] > 0.5  # the knee accelerates under +60 N m
    r.mode = "hold"
    r.steps(40)


@pytest.mark.parametrize("bad", ["nan", "inf", "short", "absurd", "unknown_names", "stale"])
def test_bad_torques_engage_the_safe_hold_and_release(sim, bad):
    r, _, _ = sim
    r.mode = "hold"
    r.steps(5)
    r.mode = bad
    r.torque = np.zeros(12)
    states = r.steps(4, timeout_s=60.0)
    for prev, cur in zip(states, states[1:]):
        expected = hold_torque(np.asarray(prev.position), np.asarray(prev.velocity))
        np.testing.assert_allclose(np.asarray(cur.effort), expected, atol=1e-9)
        assert np.all(np.isfinite(cur.position)) and np.all(np.isfinite(cur.velocity))
    r.mode = "const"
    r.torque = np.full(12, 1.5)
    after = r.steps(3)
    np.testing.assert_allclose(np.asarray(after[-1].effort), r.torque)  # released
    r.mode = "hold"
    r.steps(10)


def test_reordered_joint_names_are_mapped_by_name(sim):
    r, _, _ = sim
    r.torque = np.linspace(-20, 20, 12)
    r.mode = "reordered"
    states = r.steps(3)
    np.testing.assert_allclose(np.asarray(states[-1].effort), r.torque, atol=1e-9)
    r.mode = "hold"
    r.steps(10)


def test_no_torques_at_all_times_out_into_the_hold_and_keeps_standing(sim):
    r, _, _ = sim
    r.mode = "none"
    states = r.steps(12, timeout_s=60.0)  # 0.1 s wall timeout per step
    for prev, cur in zip(states, states[1:]):
        expected = hold_torque(np.asarray(prev.position), np.asarray(prev.velocity))
        np.testing.assert_allclose(np.asarray(cur.effort), expected, atol=1e-9)
    assert r.odom[-1].pose.pose.position.z > 0.35
    r.mode = "hold"
    r.steps(5)


def test_friction_follows_the_latched_topic_on_the_policy_grid(sim):
    r, _, _ = sim
    now = stamp_ns(r.states[-1].header.stamp)
    effective_s = now * 1e-9 + 0.101  # off-grid on purpose: applies at the next boundary
    msg = Float64MultiArray(data=[0.4, 0.25, 0.25, effective_s])
    r.friction_pub.publish(msg)
    r.steps(60)
    applied = [a for a in r.applied if a[2] == 0.25]
    assert applied, f"sim did not apply the friction: {r.applied}"
    t_applied = lockstep.seconds_to_ns(applied[-1][3])
    assert t_applied == lockstep.snap_up_to_policy_grid_ns(lockstep.seconds_to_ns(effective_s))
    np.testing.assert_allclose(applied[-1][:3], [0.4, 0.25, 0.25])
    r.friction_pub.publish(Float64MultiArray(data=[np.nan, 0.2, 0.2, 0.0]))  # ignored
    r.friction_pub.publish(Float64MultiArray(data=[-1.0, 0.2, 0.2, 0.0]))  # ignored
    r.steps(20)
    assert r.applied[-1][2] == 0.25
    now = stamp_ns(r.states[-1].header.stamp)
    r.friction_pub.publish(
        Float64MultiArray(data=[0.3, 0.2, 0.2, (now - lockstep.POLICY_DT_NS) * 1e-9])
    )
    r.steps(60)  # too late for its time: applied at the next boundary, counted as late
    assert r.applied[-1][2] == 0.2 and lockstep.seconds_to_ns(r.applied[-1][3]) >= now


def test_reset_service_resets_the_robot_and_announces_it(sim, graph):
    r, _, _ = sim
    assert r.reset_client.wait_for_service(timeout_sec=10.0)
    future = r.reset_client.call_async(Trigger.Request())
    graph.spin_until(future.done, 30.0)
    assert future.result().success
    r.steps(12)
    assert r.resets and reset_reason(r.resets[-1].frame_id) == "service"
    # The event carries this run's token, announced once on the latched session topic.
    assert len(r.session) == 1 and len(r.session[0]) == 16
    assert r.resets[-1].frame_id == reset_frame_id("service", r.session[0])
    t_reset = stamp_ns(r.resets[-1].stamp)
    assert t_reset % lockstep.POLICY_DT_NS == 0
    after = [o for o in r.odom if stamp_ns(o.header.stamp) == t_reset]
    assert after and after[0].pose.pose.position.z == pytest.approx(constants.SPAWN_HEIGHT_M)


def test_sigint_exits_cleanly_and_writes_counters(sim, graph):
    r, proc, stats = sim
    assert graph.stop(proc) == 0
    data = json.loads(stats.read_text())
    assert data["counters"]["timeouts"] >= 10 and data["counters"]["safe_steps"] >= 30
    assert data["counters"]["late_friction"] == 1
    assert data["torque_input"]["reasons"].get("non_finite", 0) >= 2
    assert data["published"]["/joint_states"] >= len(r.states)


def test_rough_terrain_at_start_up_spawns_the_robot_on_the_tile(graph, tmp_path):
    from terrain_manager.terrain_file import write_terrain_file

    terrain = write_terrain_file(tmp_path / "pyramid.npz", "pyramid_slope", difficulty=1.0)
    states: list[JointState] = []
    odom: list[Odometry] = []
    n = graph.node
    pub = n.create_publisher(JointState, "/rough/torques", reliable_qos(100))

    def answer(msg: JointState) -> None:
        states.append(msg)
        out = JointState(name=NAMES)
        out.header.stamp = msg.header.stamp
        q, qd = np.asarray(msg.position), np.asarray(msg.velocity)
        out.position, out.velocity, out.effort = q, qd, hold_torque(q, qd)
        pub.publish(out)

    n.create_subscription(JointState, "/rough/joint_states", answer, reliable_qos(1000))
    n.create_subscription(Odometry, "/rough/odom", odom.append, reliable_qos(1000))
    proc = graph.start(
        "anymal_sim", "anymal_sim_rough", terrain_file=str(terrain),
        joint_states_topic="/rough/joint_states", odom_topic="/rough/odom",
        torques_topic="/rough/torques", imu_topic="/rough/imu", contacts_topic="/rough/contacts",
        applied_friction_topic="/rough/applied", reset_event_topic="/rough/reset",
    )  # fmt: skip
    assert graph.spin_until(lambda: len(states) >= 200, 90.0), graph.logs()
    z0 = odom[0].pose.pose.position.z
    assert (
        z0 > constants.SPAWN_HEIGHT_M + 0.05
    )  # the spawn point is the platform on top of the pyramid
    assert odom[-1].pose.pose.position.z > z0 - 0.4  # standing on it, not fallen through
    assert graph.stop(proc) == 0


def test_unreadable_terrain_file_stops_the_sim_at_start_up(run_to_exit, tmp_path):
    (tmp_path / "lava.npz").write_text("not a height field")
    code, out = run_to_exit("anymal_sim", {"terrain_file": str(tmp_path / "lava.npz")})
    assert code == 2 and "terrain" in out, out
