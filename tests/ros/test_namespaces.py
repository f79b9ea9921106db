"""Two robots in one graph: `-r __ns:=/robot1` moves a whole stack, and resets are the sim's.

Each robot is a full lockstep stack (sim, actuator, controller) started with the launcher's
node_command in its own namespace. Every topic is relative, so the two stacks share nothing
but the graph (each sim publishes its own `clock`); with global names both controllers read
both simulators' states, and every count below is off.
"""

from __future__ import annotations

import json

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import set_stamp, stamp_ns
from anymal_sim import lockstep

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROBOTS = ("/robot1", "/robot2")
DURATION_S = 3.0


@pytest.fixture(scope="module")
def robots(graph, untrained_policy, tmp_path_factory):
    stats_dir = tmp_path_factory.mktemp("stats")
    clock_ns = {ns: 0 for ns in ROBOTS}
    procs: dict[str, list] = {}
    diagnostics: dict[str, list[dict[str, str]]] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            diagnostics.setdefault(status.name, []).append(values)

    graph.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 100)
    for ns in ROBOTS:
        tag = ns.strip("/")
        stats = {pkg: str(stats_dir / f"{tag}_{pkg}.json") for pkg in
                 ("anymal_sim", "actuator_net", "rl2_controller")}  # fmt: skip
        graph.node.create_subscription(
            Clock, f"{ns}/clock",
            lambda m, ns=ns: clock_ns.__setitem__(ns, stamp_ns(m.clock)), reliable_qos(100),
        )  # fmt: skip
        procs[ns] = [
            graph.start_in_namespace(
                "rl2_controller", f"{tag}_controller", ns,
                policy_path=str(untrained_policy), stats_file=stats["rl2_controller"],
            ),
            graph.start_in_namespace(
                "actuator_net", f"{tag}_actuator", ns, model="ideal_pd",
                stats_file=stats["actuator_net"],
            ),
            graph.start_in_namespace(
                "anymal_sim", f"{tag}_sim", ns, duration_s=DURATION_S, autostart=False,
                clock_topic="clock", min_state_subscribers=2, min_odom_subscribers=1,
                stats_file=stats["anymal_sim"],
            ),
        ]  # fmt: skip
    return {"clock_ns": clock_ns, "procs": procs, "stats": stats_dir, "diag": diagnostics}


def test_two_namespaced_robots_step_without_cross_talk_and_only_the_sims_resets_count(
    robots, graph
):
    clock_ns = robots["clock_ns"]
    client = graph.node.create_client(Trigger, "/robot1/anymal_sim/reset")
    starts = [graph.node.create_client(Trigger, f"{ns}/anymal_sim/start") for ns in ROBOTS]
    for c in (client, *starts):
        assert c.wait_for_service(timeout_sec=180.0)

    # A forged reset (no session token) and the sim's own reset, both for robot1 only.
    forged_pub = graph.node.create_publisher(
        Header, "/robot1/anymal_sim/reset_event", latched_qos(10)
    )
    for k in range(1, 6):
        forged = Header(frame_id="fall")
        set_stamp(forged.stamp, k * lockstep.POLICY_DT_NS)
        forged_pub.publish(forged)
    future = client.call_async(Trigger.Request())
    assert graph.spin_until(future.done, 30.0) and future.result().success
    # The reset is asked before the sims start (autostart off), so it cannot miss a 3 s run
    # that takes well under a second of wall time: it applies at the first policy boundary.
    for c in starts:
        future = c.call_async(Trigger.Request())
        assert graph.spin_until(future.done, 30.0) and future.result().success
    started = graph.spin_until(lambda: all(t > 0 for t in clock_ns.values()), 180.0)
    assert started, f"{clock_ns}\n{graph.logs()}"

    def writers(topic: str) -> int:
        return graph.node.count_publishers(topic)

    for ns in ROBOTS:  # one writer of each robot's state: its own simulator
        for topic in ("joint_states", "joint_targets", "joint_torques"):
            name = f"{ns}/{topic}"
            graph.spin_until(lambda name=name: writers(name) >= 1, 10.0)  # discovery
            assert writers(name) == 1, name
    assert writers("/joint_states") == 0 and writers("/clock") == 0
    end_ns = lockstep.seconds_to_ns(DURATION_S)
    done = graph.spin_until(lambda: all(t >= end_ns for t in clock_ns.values()), 300.0)
    assert done, f"{clock_ns}\n{graph.logs()}"
    diag = robots["diag"]  # every node reports its health under its own namespaced name
    names = [f"{ns}/{node}" for ns in ROBOTS for node in ("anymal_sim", "actuator_net",
                                                          "rl2_controller")]  # fmt: skip
    # /diagnostics runs on wall time (1 Hz): wait for two reports of each, not a fixed sleep
    graph.spin_until(lambda: all(len(diag.get(n, [])) >= 2 for n in names), 15.0)
    for ns in ROBOTS:
        for node in ("anymal_sim", "actuator_net", "rl2_controller"):
            assert len(diag.get(f"{ns}/{node}", [])) >= 2, (ns, node, sorted(diag))
        steps = [int(v["steps"]) for v in diag[f"{ns}/anymal_sim"]]
        assert steps[-1] > steps[0]  # the counter moved while we watched
    for ns in ROBOTS:
        for proc in robots["procs"][ns]:
            assert graph.stop(proc) == 0, graph.logs()
    stats = {p.stem: json.loads(p.read_text()) for p in robots["stats"].glob("*.json")}
    for ns in ROBOTS:
        tag = ns.strip("/")
        sim = stats[f"{tag}_anymal_sim"]
        act, ctrl = stats[f"{tag}_actuator_net"], stats[f"{tag}_rl2_controller"]
        states = sim["published"][f"{ns}/joint_states"]
        assert states == round(DURATION_S / 0.005) + 1
        # Each node saw exactly its own robot's stream: one answer per state / per tick.
        assert act["published"][f"{ns}/joint_torques"] == states, (ns, act)
        assert ctrl["published"][f"{ns}/joint_targets"] == (states - 1) // 4 + 1, (ns, ctrl)
        assert ctrl["inputs"]["bad_messages"] == 0 and act["state_input"]["bad_messages"] == 0
        assert sim["counters"]["timeouts"] == 0 and ctrl["counters"]["timeouts"] == 0
        resets = 1 if ns == "/robot1" else 0
        assert sim["counters"]["resets"] == resets  # the service reset, on robot1 only
        # (on failure: the counters say which node refused the sim's reset, the logs why)
        why = (ns, ctrl["counters"], act["counters"], graph.logs())
        assert ctrl["counters"]["resets"] == resets and act["counters"]["resets"] == resets, why
    assert stats["robot1_rl2_controller"]["counters"]["rejected_resets"] == 5
    assert stats["robot1_actuator_net"]["counters"]["rejected_resets"] == 5
    assert stats["robot2_rl2_controller"]["counters"]["rejected_resets"] == 0
