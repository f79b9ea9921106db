"""rl2_controller alone: 50 Hz of sim time, the training observation, safe states, bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Header, String

from anymal_ros.input_validation import reset_frame_id
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import set_stamp, stamp_ns
from anymal_sim import constants, lockstep
from anymal_sim.world_readings import _quat_to_rotmat
from rl2_controller.observation import build_observation
from rl2_controller.policy import DeployedPolicy

pytestmark = pytest.mark.ros

NAMES = list(constants.JOINT_NAMES)
DEFAULT = constants.DEFAULT_JOINT_POS_RAD
SESSION = "0123456789abcdef"  # the fake sim's reset token


class FakeSim:
    """Publishes joint states and odometry every 5 ms of sim time; collects targets."""

    def __init__(self, graph, prefix: str = "/c") -> None:
        n = graph.node
        self.graph = graph
        self.targets: list[JointState] = []
        self.hidden: list[Float32MultiArray] = []
        self.js_pub = n.create_publisher(JointState, f"{prefix}/joint_states", reliable_qos(100))
        self.odom_pub = n.create_publisher(Odometry, f"{prefix}/odom", reliable_qos(100))
        self.cmd_pub = n.create_publisher(TwistStamped, f"{prefix}/cmd_vel", latched_qos(64))
        self.reset_pub = n.create_publisher(Header, f"{prefix}/reset_event", latched_qos(10))
        self.session_pub = n.create_publisher(String, f"{prefix}/session", latched_qos(1))
        self.session_pub.publish(String(data=SESSION))
        n.create_subscription(
            JointState, f"{prefix}/targets", self.targets.append, reliable_qos(1000)
        )
        n.create_subscription(
            Float32MultiArray, f"{prefix}/hidden", self.hidden.append, reliable_qos(1000)
        )
        self.step = 0
        self.inputs: dict[int, tuple] = {}  # tick stamp -> what the policy should have seen

    def state(self, rng: np.random.Generator):
        q = DEFAULT + 0.05 * rng.standard_normal(12)
        qd = rng.standard_normal(12)
        v, w = 0.3 * rng.standard_normal(3), 0.3 * rng.standard_normal(3)
        quat = np.array([1.0, 0.02, -0.03, 0.1])
        return q, qd, v, w, quat / np.linalg.norm(quat)

    def publish(self, q, qd, v, w, quat, odom=True, names=NAMES, ns=None) -> int:
        ns = lockstep.step_stamp_ns(self.step) if ns is None else ns
        js = JointState(name=list(names), position=q, velocity=qd, effort=np.zeros(len(q)))
        set_stamp(js.header.stamp, ns)
        self.js_pub.publish(js)
        if odom:
            o = Odometry()
            set_stamp(o.header.stamp, ns)
            t = o.twist.twist
            t.linear.x, t.linear.y, t.linear.z = (float(x) for x in v)
            t.angular.x, t.angular.y, t.angular.z = (float(x) for x in w)
            ori = o.pose.pose.orientation
            ori.w, ori.x, ori.y, ori.z = (float(x) for x in quat)
            self.odom_pub.publish(o)
        self.step += 1
        return ns

    def command(self, t_s: float, vx: float, vy: float, wz: float) -> None:
        msg = TwistStamped()
        set_stamp(msg.header.stamp, lockstep.seconds_to_ns(t_s))
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z = vx, vy, wz
        self.cmd_pub.publish(msg)

    def wait(self, count: int, timeout_s: float = 30.0) -> None:
        ok = self.graph.spin_until(lambda: len(self.targets) >= count, timeout_s)
        assert ok, f"{len(self.targets)}/{count} targets\n{self.graph.logs()}"


@pytest.fixture(scope="module")
def controller(graph, untrained_policy, tmp_path_factory):
    stats = tmp_path_factory.mktemp("c") / "stats.json"
    proc = graph.start(
        "rl2_controller", "rl2_controller", policy_path=str(untrained_policy),
        joint_states_topic="/c/joint_states", odom_topic="/c/odom", cmd_vel_topic="/c/cmd_vel",
        joint_targets_topic="/c/targets", hidden_topic="/c/hidden", publish_hidden=True,
        reset_event_topic="/c/reset_event", session_topic="/c/session", input_timeout_s=0.05,
        stats_file=str(stats),
    )  # fmt: skip
    graph.wait_for_topic("/c/targets", timeout_s=90.0)  # the node is up ...
    graph.spin_for(1.0)
    early_state_readers = graph.node.count_subscribers("/c/joint_states")
    sim = FakeSim(graph)  # ... and subscribes to the state once FakeSim reads the targets
    sim.early_state_readers = early_state_readers
    graph.wait_for_subscriber("/c/joint_states", timeout_s=90.0)
    graph.wait_for_subscriber("/c/odom")
    graph.wait_for_topic("/c/targets")
    graph.spin_for(0.5)
    yield sim, proc, stats


def test_targets_at_50_hz_of_sim_time_equal_the_offline_policy(controller, untrained_policy):
    sim, _, _ = controller
    sim.command(0.0, 0.5, 0.0, 0.2)
    sim.command(0.1, -0.3, 0.4, 0.0)  # valid from t = 0.1 s
    sim.graph.spin_for(0.3)
    rng = np.random.default_rng(0)
    offline = DeployedPolicy.load(untrained_policy)
    last_action = np.zeros(12)
    expected = []
    for k in range(40):  # 0.2 s of sim time
        q, qd, v, w, quat = sim.state(rng)
        ns = sim.publish(q, qd, v, w, quat)
        if k % 4 == 0:
            cmd = [0.5, 0.0, 0.2] if ns < lockstep.seconds_to_ns(0.1) else [-0.3, 0.4, 0.0]
            g = -_quat_to_rotmat(quat[None])[:, 2, :]
            obs = build_observation(
                v[None], w[None], g, np.array([cmd]), q[None], qd[None], last_action[None]
            )
            action = offline.act(obs[0])
            expected.append(DEFAULT + constants.ACTION_SCALE * action)
            last_action = action
            sim.wait(len(expected))
    stamps = [stamp_ns(m.header.stamp) for m in sim.targets[:10]]
    assert stamps == [i * lockstep.POLICY_DT_NS for i in range(10)]  # 50 Hz on the sim clock
    got = np.array([m.position for m in sim.targets[:10]])
    np.testing.assert_allclose(got, np.array(expected), atol=1e-6)
    assert all(list(m.name) == NAMES for m in sim.targets)
    assert sim.graph.spin_until(lambda: len(sim.hidden) >= 10, 10.0)
    assert len(sim.hidden[-1].data) == 16  # the GRU state: 2 layers x 8 units


def test_state_is_subscribed_only_once_a_targets_reader_is_matched(controller):
    sim, _, _ = controller
    # Otherwise the sim could start while the first targets can still be lost to discovery.
    assert sim.early_state_readers == 0
    assert sim.graph.node.count_subscribers("/c/joint_states") == 1


def test_with_min_output_subscribers_the_state_waits_for_a_gru_state_reader(
    graph, untrained_policy
):
    # The slip test's recorder: a state that arrives early (a foreign publisher's, or step 0)
    # is answered with targets AND a GRU state, and a sample written before its writer matched
    # the recorder's reader was lost from the bag.
    proc = graph.start(
        "rl2_controller", "rl2_controller_outputs", policy_path=str(untrained_policy),
        joint_states_topic="/o/joint_states", odom_topic="/o/odom", cmd_vel_topic="/o/cmd_vel",
        joint_targets_topic="/o/targets", hidden_topic="/o/hidden", publish_hidden=True,
        reset_event_topic="/o/reset_event", session_topic="/o/session",
        min_output_subscribers=1,
    )  # fmt: skip
    targets: list[JointState] = []
    graph.node.create_subscription(JointState, "/o/targets", targets.append, reliable_qos(10))
    graph.wait_for_topic("/o/hidden", timeout_s=90.0)
    graph.spin_for(1.5)
    assert graph.node.count_subscribers("/o/joint_states") == 0  # the targets alone: not yet
    hidden: list[Float32MultiArray] = []
    graph.node.create_subscription(Float32MultiArray, "/o/hidden", hidden.append, reliable_qos(10))
    graph.wait_for_subscriber("/o/joint_states", timeout_s=30.0)
    graph.wait_for_subscriber("/o/odom")
    assert graph.stop(proc) == 0, graph.logs()


@pytest.mark.parametrize(
    "bad", ["nan_joint", "short_joint", "unknown_names", "nan_odom", "bad_quaternion", "no_odom"]
)
def test_bad_inputs_at_a_tick_publish_the_default_pose_and_recover(controller, bad):
    sim, _, _ = controller
    rng = np.random.default_rng(1)
    sim.step += (-sim.step) % 4
    count = len(sim.targets)
    q, qd, v, w, quat = sim.state(rng)
    names, odom = NAMES, True
    if bad == "nan_joint":
        q[1] = np.nan
    elif bad == "short_joint":
        q, qd, names = q[:10], qd[:10], NAMES[:10]
    elif bad == "unknown_names":
        names = ["X", *NAMES[1:]]
    elif bad == "nan_odom":
        v[0] = np.nan
    elif bad == "bad_quaternion":
        quat = np.array([0.5, 0.0, 0.0, 0.0])
    elif bad == "no_odom":
        odom = False
    ns = sim.publish(q, qd, v, w, quat, odom=odom, names=names)
    sim.wait(count + 1)
    safe = sim.targets[-1]
    assert stamp_ns(safe.header.stamp) == ns
    np.testing.assert_array_equal(np.asarray(safe.position), DEFAULT)
    for _ in range(3):
        sim.publish(*sim.state(rng))
    sim.publish(*sim.state(rng))  # the next tick is a valid one
    sim.wait(count + 2)
    assert np.all(np.isfinite(sim.targets[-1].position))
    assert np.any(np.asarray(sim.targets[-1].position) != DEFAULT)  # the policy is back


def test_stale_backwards_and_absurd_stamps_are_ignored(controller):
    sim, _, _ = controller
    rng = np.random.default_rng(2)
    sim.step += (-sim.step) % 4
    count = len(sim.targets)
    now = lockstep.step_stamp_ns(sim.step)
    sim.publish(*sim.state(rng), ns=now - 40 * lockstep.POLICY_DT_NS)  # backwards: ignored
    sim.publish(*sim.state(rng), ns=now + lockstep.seconds_to_ns(50.0))  # a jump: ignored
    sim.graph.spin_for(0.3)
    assert len(sim.targets) == count
    sim.step += (-sim.step) % 4
    sim.publish(*sim.state(rng))
    sim.wait(count + 1)
    assert stamp_ns(sim.targets[-1].header.stamp) >= now


def test_a_command_that_arrives_after_its_tick_is_counted_late(controller, graph):
    sim, _, _ = controller
    rng = np.random.default_rng(4)
    sim.step += (-sim.step) % 4
    count = len(sim.targets)
    tick_ns = sim.publish(*sim.state(rng))
    sim.wait(count + 1)
    sim.command(tick_ns * 1e-9, 0.5, 0.0, 0.0)  # valid from a tick that already ran
    sim.command(tick_ns * 1e-9 + 100.0, 0.5, 0.0, 0.0)  # ahead of time: not late
    graph.spin_for(0.3)
    sim.step += (-sim.step) % 4
    sim.publish(*sim.state(rng))
    sim.wait(count + 2)  # the late command counts in the stats (checked at shutdown below)


def test_absurd_commands_fall_back_to_zero_and_commands_are_clipped(controller, graph):
    sim, proc, stats = controller
    sim.command(0.0, 1e6, 0.0, 0.0)
    graph.spin_for(0.3)
    rng = np.random.default_rng(3)
    sim.step += (-sim.step) % 4
    count = len(sim.targets)
    sim.publish(*sim.state(rng))
    sim.wait(count + 1)
    assert np.all(np.isfinite(sim.targets[-1].position))
    reset = Header(frame_id=reset_frame_id("fall", SESSION))
    set_stamp(reset.stamp, lockstep.step_stamp_ns(sim.step))
    sim.reset_pub.publish(reset)
    graph.spin_for(0.3)
    for frame_id in ("fall", reset_frame_id("fall", "not-the-token")):  # forged: refused
        forged = Header(frame_id=frame_id)
        set_stamp(forged.stamp, lockstep.step_stamp_ns(sim.step + 4))
        sim.reset_pub.publish(forged)
    sim.reset_pub.publish(reset)  # a replay of the real one: refused
    graph.spin_for(0.3)
    assert graph.stop(proc) == 0
    data = json.loads(stats.read_text())
    assert data["cmd_vel"]["reasons"].get("magnitude", 0) >= 1
    assert data["counters"]["resets"] == 1 and data["counters"]["safe_ticks"] >= 6
    assert data["counters"]["rejected_resets"] == 3
    assert data["counters"]["late_cmd_vel"] == 1
    assert data["tick_ms_p99"] is not None and data["published"]["/c/targets"] == len(sim.targets)


@pytest.mark.parametrize("case", ["missing", "corrupt", "incompatible"])
def test_missing_corrupt_or_incompatible_policy_stops_at_start_up(
    case, untrained_policy, tmp_path, run_to_exit
):
    if case == "missing":
        path = tmp_path / "no_policy"
    elif case == "corrupt":
        path = tmp_path / "corrupt"
        path.mkdir()
        (path / "policy.pt").write_bytes(b"\x00garbage" * 100)
        (path / "policy.json").write_text((untrained_policy / "policy.json").read_text())
    else:
        path = tmp_path / "incompatible"
        path.mkdir()
        (path / "policy.pt").write_bytes((untrained_policy / "policy.pt").read_bytes())
        meta = json.loads((untrained_policy / "policy.json").read_text())
        meta["action_scale"] = 0.25
        (path / "policy.json").write_text(json.dumps(meta))
    code, out = run_to_exit("rl2_controller", {"policy_path": str(path)})
    assert code == 2, out
    assert "cannot start" in out and str(path) in out


@pytest.fixture(scope="module")
def blind_estimator_policy(tmp_path_factory):
    from rl2_controller.policy import export_untrained_policy

    return export_untrained_policy(
        tmp_path_factory.mktemp("blind") / "pol", "ppo-rnn-concat",
        observation="no_lin_vel", estimator=True,
    )  # fmt: skip


def test_a_45d_estimator_policy_gets_its_observation_and_publishes_its_ground_estimate(
    graph, blind_estimator_policy
):
    estimates: list[JointState] = []
    graph.node.create_subscription(JointState, "/e/estimate", estimates.append, reliable_qos(100))
    proc = graph.start(
        "rl2_controller", "rl2_controller_blind", policy_path=str(blind_estimator_policy),
        joint_states_topic="/e/joint_states", odom_topic="/e/odom", cmd_vel_topic="/e/cmd_vel",
        joint_targets_topic="/e/targets", ground_estimate_topic="/e/estimate",
        reset_event_topic="/e/reset_event", session_topic="/e/session",
    )  # fmt: skip
    graph.wait_for_topic("/e/targets", timeout_s=90.0)
    sim = FakeSim(graph, prefix="/e")
    graph.wait_for_subscriber("/e/joint_states", timeout_s=90.0)
    graph.wait_for_subscriber("/e/odom")
    graph.spin_for(0.5)
    rng = np.random.default_rng(1)
    offline = DeployedPolicy.load(blind_estimator_policy)
    last_action, expected, expected_mu = np.zeros(12), [], []
    for k in range(20):
        q, qd, v, w, quat = sim.state(rng)
        sim.publish(q, qd, v, w, quat)
        if k % 4 == 0:
            g = -_quat_to_rotmat(quat[None])[:, 2, :]
            obs = build_observation(
                v[None], w[None], g, np.zeros((1, 3)), q[None], qd[None], last_action[None],
                observation="no_lin_vel",
            )  # fmt: skip
            assert obs.shape == (1, 45)
            last_action = offline.act(obs[0])
            expected.append(DEFAULT + constants.ACTION_SCALE * last_action)
            expected_mu.append(offline.ground_estimate["mu"])
            sim.wait(len(expected))
    assert graph.spin_until(lambda: len(estimates) >= len(expected), 10.0)
    got = np.array([m.position for m in sim.targets[: len(expected)]])
    np.testing.assert_allclose(got, np.array(expected), atol=1e-6)
    assert list(estimates[0].name) == ["mu", "base_lin_vel_x", "base_lin_vel_y", "base_lin_vel_z"]
    assert [stamp_ns(m.header.stamp) for m in estimates] == [
        stamp_ns(m.header.stamp) for m in sim.targets[: len(estimates)]
    ]
    np.testing.assert_allclose([m.position[0] for m in estimates], expected_mu, atol=1e-5)
    assert graph.stop(proc) == 0, graph.logs()


def test_an_observation_parameter_that_disagrees_with_the_export_stops_at_start_up(
    blind_estimator_policy, run_to_exit
):
    code, out = run_to_exit(
        "rl2_controller",
        {"policy_path": str(blind_estimator_policy), "observation": "with_lin_vel"},
    )
    assert code == 2, out
    assert "trained on observation 'no_lin_vel'" in out and "with_lin_vel" in out


def test_controller_projected_gravity_is_bit_identical_to_the_simulator():
    from anymal_sim.world_readings import _quat_to_rotmat
    from rl2_controller.deployment import projected_gravity

    rng = np.random.default_rng(0)
    for _ in range(2000):
        q = rng.standard_normal(4)
        q /= np.linalg.norm(q)
        np.testing.assert_array_equal(projected_gravity(q), -_quat_to_rotmat(q[None])[:, 2, :])
