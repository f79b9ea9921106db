"""actuator_net alone: torques per state, the tick handshake, safe states, start-up failures."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from actuator_net.ideal_pd import IdealPD
from anymal_ros.qos import reliable_qos
from anymal_ros.stamps import set_stamp, stamp_ns
from anymal_sim import constants, lockstep

pytestmark = pytest.mark.ros

NAMES = list(constants.JOINT_NAMES)
DEFAULT = constants.DEFAULT_JOINT_POS_RAD


class Driver:
    """Plays the sim (joint states) and the controller (targets); collects torques."""

    def __init__(self, graph, prefix: str) -> None:
        self.graph = graph
        n = graph.node
        self.torques: list[JointState] = []
        self.state_pub = n.create_publisher(
            JointState, f"/{prefix}/joint_states", reliable_qos(100)
        )
        self.target_pub = n.create_publisher(JointState, f"/{prefix}/targets", reliable_qos(100))
        n.create_subscription(
            JointState, f"/{prefix}/torques", self.torques.append, reliable_qos(1000)
        )
        self.step = 0

    @staticmethod
    def msg(ns: int, position, velocity=None, names=NAMES) -> JointState:
        m = JointState(name=list(names))
        set_stamp(m.header.stamp, ns)
        m.position = np.asarray(position, dtype=float)
        m.velocity = np.zeros(len(position)) if velocity is None else np.asarray(velocity, float)
        m.effort = np.zeros(len(m.position))
        return m

    def send_state(self, q, qd=None, names=NAMES, ns=None) -> int:
        ns = lockstep.step_stamp_ns(self.step) if ns is None else ns
        self.state_pub.publish(self.msg(ns, q, qd, names))
        self.step += 1
        return ns

    def send_targets(self, ns: int, targets, names=NAMES) -> None:
        self.target_pub.publish(self.msg(ns, targets, names=names))

    def wait(self, count: int, timeout_s: float = 30.0) -> list[JointState]:
        ok = self.graph.spin_until(lambda: len(self.torques) >= count, timeout_s)
        assert ok, f"{len(self.torques)}/{count} torques\n{self.graph.logs()}"
        return self.torques[:count]

    def last_effort(self) -> np.ndarray:
        return np.asarray(self.torques[-1].effort)


def start_actuator(graph, prefix: str, tmp_path, **params):
    stats = tmp_path / f"{prefix}.json"
    proc = graph.start(
        "actuator_net", f"actuator_{prefix}",
        joint_states_topic=f"/{prefix}/joint_states", joint_targets_topic=f"/{prefix}/targets",
        torques_topic=f"/{prefix}/torques", target_timeout_s=0.05, stats_file=str(stats),
        **params,
    )  # fmt: skip
    graph.wait_for_topic(f"/{prefix}/torques", timeout_s=90.0)  # the node is up ...
    graph.spin_for(1.0)
    early_state_readers = graph.node.count_subscribers(f"/{prefix}/joint_states")
    driver = Driver(graph, prefix)  # ... and subscribes once the Driver's links are matched
    driver.early_state_readers = early_state_readers
    graph.wait_for_subscriber(f"/{prefix}/joint_states", timeout_s=90.0)
    graph.wait_for_subscriber(f"/{prefix}/targets")
    graph.wait_for_topic(f"/{prefix}/torques")
    graph.spin_for(0.5)
    return driver, proc, stats


@pytest.fixture(scope="module")
def pd_node(graph, tmp_path_factory):
    driver, proc, stats = start_actuator(
        graph, "pd", tmp_path_factory.mktemp("a"), model="ideal_pd"
    )
    yield driver, proc, stats


def test_tick_waits_for_its_targets_then_torques_are_the_model_output(pd_node):
    d, _, _ = pd_node
    rng = np.random.default_rng(0)
    pd = IdealPD()
    for i in range(12):  # three policy periods
        q, qd = DEFAULT + 0.05 * rng.standard_normal(12), rng.standard_normal(12)
        ns = d.send_state(q, qd)
        if lockstep.is_policy_step(lockstep.step_index(ns)):
            d.graph.spin_for(0.01)
            assert len(d.torques) == i  # the tick waits for the targets stamped with it
            targets = DEFAULT + 0.1 * rng.standard_normal(12)
            d.send_targets(ns, targets)
        d.wait(i + 1)
        out = d.torques[-1]
        assert stamp_ns(out.header.stamp) == ns and list(out.name) == NAMES
        expected = pd.torques(targets[None], q[None], qd[None])[0]
        np.testing.assert_allclose(np.asarray(out.effort), expected, atol=1e-12)
        np.testing.assert_allclose(np.asarray(out.position), q)  # echo of the state answered


def test_state_is_subscribed_only_once_torque_reader_and_target_writer_match(pd_node):
    d, _, _ = pd_node
    # Otherwise the sim could start while the first targets or torques can still be lost.
    assert d.early_state_readers == 0
    assert d.graph.node.count_subscribers("/pd/joint_states") == 1


def test_missing_targets_time_out_into_the_default_pose_hold(pd_node):
    d, _, _ = pd_node
    d.step += (-d.step) % 4
    q = DEFAULT + 0.2
    count = len(d.torques)
    for i in range(8):  # no targets at all for two periods: the old ones go stale
        d.send_state(q)
        d.wait(count + i + 1)
    hold = IdealPD().torques(DEFAULT[None], q[None], np.zeros((1, 12)))[0]
    np.testing.assert_allclose(d.last_effort(), hold, atol=1e-12)


@pytest.mark.parametrize(
    "bad",
    ["nan_position", "inf_velocity", "short", "unknown_names", "absurd_velocity", "backwards"],
)
def test_invalid_joint_states_give_zero_torque_and_release(pd_node, bad):
    d, _, _ = pd_node
    d.step += (-d.step) % 4 + 1  # a non-tick step: no target wait involved
    good_q = DEFAULT + 0.1
    ns = lockstep.step_stamp_ns(d.step - 1)
    d.send_targets(lockstep.policy_tick_ns(lockstep.step_stamp_ns(d.step)), DEFAULT)
    q, qd, names = good_q.copy(), np.zeros(12), NAMES
    if bad == "nan_position":
        q[2] = np.nan
    elif bad == "inf_velocity":
        qd[7] = np.inf
    elif bad == "short":
        q, qd, names = q[:11], qd[:11], NAMES[:11]
    elif bad == "unknown_names":
        names = [*NAMES[:11], "LF_FOOT"]
    elif bad == "absurd_velocity":
        qd[0] = 1e6
    count = len(d.torques)
    if bad == "backwards":
        d.send_state(good_q, ns=ns - lockstep.POLICY_DT_NS * 10)  # rejected: no output at all
        d.graph.spin_for(0.2)
        assert len(d.torques) == count
    else:
        d.send_state(q, qd, names)
        d.wait(count + 1)
        assert np.all(d.last_effort() == 0.0)
    d.send_state(good_q)  # valid again: the PD answers
    d.wait(len(d.torques) + 1 if bad == "backwards" else count + 2)
    assert np.all(np.isfinite(d.last_effort())) and np.any(d.last_effort() != 0.0)


@pytest.mark.parametrize("bad", ["nan", "absurd", "stale", "reordered"])
def test_targets_are_validated_and_reordered_by_name(pd_node, bad):
    d, _, _ = pd_node
    d.step += (-d.step) % 4
    q = DEFAULT + 0.05
    ns = d.send_state(q)
    targets = DEFAULT + np.linspace(-0.2, 0.2, 12)
    count = len(d.torques)
    if bad == "nan":
        bad_targets = targets.copy()
        bad_targets[4] = np.nan
        d.send_targets(ns, bad_targets)
    elif bad == "absurd":
        d.send_targets(ns, targets + 50.0)
    elif bad == "stale":
        d.send_targets(ns - 10 * lockstep.POLICY_DT_NS, targets)
    else:
        d.send_targets(ns, targets[::-1].copy(), names=NAMES[::-1])
    d.wait(count + 1)
    pd = IdealPD()
    if bad == "reordered":
        expected = pd.torques(targets[None], q[None], np.zeros((1, 12)))[0]
    else:
        expected = pd.torques(DEFAULT[None], q[None], np.zeros((1, 12)))[0]  # hold
    np.testing.assert_allclose(d.last_effort(), expected, atol=1e-12)


def test_learned_net_keeps_per_joint_history_across_messages(graph, tmp_path):
    from actuator_net.net import LearnedActuator

    d, proc, stats = start_actuator(graph, "net", tmp_path, model="learned")
    offline = LearnedActuator(1)
    rng = np.random.default_rng(1)
    targets = DEFAULT + 0.2 * rng.standard_normal(12)
    expected = []
    for i in range(16):
        q, qd = DEFAULT + 0.05 * rng.standard_normal(12), 2 * rng.standard_normal(12)
        ns = d.send_state(q, qd)
        if i % 4 == 0:
            d.send_targets(ns, targets)
        expected.append(offline.torques(targets[None], q[None], qd[None])[0])
        d.wait(i + 1)
    got = np.array([m.effort for m in d.torques])
    # Same model, other process: float rounding differs (torch threads, and the exp-form tanh
    # of CPUs without AVX-512 turns a 1-ulp input difference into ~1e-7 absolute), ~2e-5 N m.
    np.testing.assert_allclose(got, np.array(expected), atol=1e-4)
    assert np.all(np.abs(got) <= constants.TORQUE_LIMIT_NM) and np.all(np.isfinite(got))
    # A fresh net on the last sample alone differs: the node really used the history.
    fresh = LearnedActuator(1).torques(targets[None], q[None], qd[None])[0]
    assert np.max(np.abs(fresh - got[-1])) > 1e-3
    assert graph.stop(proc) == 0
    data = json.loads(stats.read_text())
    assert data["published"]["/net/torques"] == 16 and data["model"] == "learned"


def test_a_flood_of_flapping_bad_states_logs_a_bounded_number_of_lines(pd_node, graph):
    d, proc, _ = pd_node
    log_path = proc.log_path
    before = len(log_path.read_text().splitlines())
    count = len(d.torques)
    bad_q = DEFAULT.copy()
    bad_q[0] = np.nan
    for i in range(200):  # bad, good, bad, ...: each bad one used to start a logged episode
        if lockstep.is_policy_step(d.step):
            d.send_targets(lockstep.step_stamp_ns(d.step), DEFAULT)
        d.send_state(bad_q if i % 2 == 0 else DEFAULT + 0.1)
    d.wait(count + 200)
    graph.spin_for(0.5)
    new = log_path.read_text().splitlines()[before:]
    flood = [line for line in new if "joint states" in line]
    assert len(flood) <= 4, "\n".join(flood[:10])  # was 200 lines (one per bad + recovery)


def test_torques_stay_finite_and_limited_under_random_abuse(pd_node):
    d, proc, stats = pd_node
    rng = np.random.default_rng(2)
    count = len(d.torques)
    for _ in range(30):
        q = DEFAULT + rng.uniform(-5, 5, 12)
        qd = rng.uniform(-90, 90, 12)
        d.send_state(q, qd)
        if rng.random() < 0.5:
            d.send_targets(
                lockstep.policy_tick_ns(lockstep.step_stamp_ns(d.step - 1)),
                DEFAULT + rng.uniform(-3, 3, 12),
            )
    d.wait(count + 30)
    efforts = np.array([m.effort for m in d.torques])
    assert np.all(np.isfinite(efforts)) and np.all(np.abs(efforts) <= constants.TORQUE_LIMIT_NM)
    assert d.graph.stop(proc) == 0
    data = json.loads(stats.read_text())
    assert data["state_input"]["episodes"] >= 1 and data["target_input"]["bad_messages"] >= 3


@pytest.mark.parametrize("case", ["missing", "corrupt", "bad_model"])
def test_missing_or_corrupt_weights_stop_the_node_at_start_up(tmp_path, case, run_to_exit):
    params: dict[str, object] = {"model": "learned"}
    if case == "missing":
        params["weights_path"] = str(tmp_path / "nope.npz")
    elif case == "corrupt":
        bad = tmp_path / "bad.npz"
        bad.write_bytes(b"this is not an npz archive")
        params["weights_path"] = str(bad)
    else:
        params["model"] = "hydraulic"
    code, out = run_to_exit("actuator_net", params)
    assert code == 2, out
    assert "cannot start" in out
    assert {"missing": "not found", "corrupt": "corrupt", "bad_model": "model must"}[case] in out
