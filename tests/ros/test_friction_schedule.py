"""A dense friction schedule reaches the simulator change by change, and the nodes count it.

The terrain manager sends each change lead_s (2 s) ahead on a latched topic; a 20 ms schedule
therefore has 100 changes in flight at once. With a history of 10 and a 64-item queue that
deleted the item due next, 1 of 150 changes was applied and nobody noticed.
"""

from __future__ import annotations

import json

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock

from anymal_ros.qos import reliable_qos
from anymal_ros.stamps import stamp_ns
from anymal_sim import constants, lockstep

pytestmark = pytest.mark.ros

PERIOD_S, DURATION_S = 0.02, 3.0
N_CHANGES = round(DURATION_S / PERIOD_S)  # 150


def dense_schedule(period_s: float, n: int) -> str:
    rows = [f"  - {{time_s: {i * period_s:.3f}, fi: {0.3 + 0.4 * (i % 2):.1f}}}" for i in range(n)]
    return "schedule:\n" + "\n".join(rows) + "\n"


def test_a_20_ms_schedule_for_3_s_applies_every_change(graph, tmp_path):
    schedule = tmp_path / "dense.yaml"
    schedule.write_text(dense_schedule(PERIOD_S, N_CHANGES))
    sim_stats, tm_stats = tmp_path / "sim.json", tmp_path / "tm.json"
    # Real-time mode with nothing answering: the sim steps on its own (safe torque) and
    # visits every policy boundary, which is all that friction needs.
    sim = graph.start(
        "anymal_sim", "sim_dense", mode="realtime", real_time_factor=1.0,
        duration_s=DURATION_S + 0.1, min_state_subscribers=0, start_timeout_s=3.0,
        stats_file=str(sim_stats), auto_reset_on_fall=False,
    )  # fmt: skip
    terrain = graph.start(
        "terrain_manager", "terrain_dense", condition=str(schedule),
        horizon_s=DURATION_S, stats_file=str(tm_stats),
    )  # fmt: skip
    diagnostics: dict[str, dict[str, str]] = {}
    graph.node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diagnostics.update({s.name: {kv.key: kv.value for kv in s.values}
                                      for s in m.status}), 10,
    )  # fmt: skip
    clock_ns = [0]
    graph.node.create_subscription(
        Clock, "/clock", lambda m: clock_ns.__setitem__(0, stamp_ns(m.clock)), reliable_qos(10)
    )
    end_ns = lockstep.seconds_to_ns(DURATION_S + 0.1) - lockstep.POLICY_DT_NS
    assert graph.spin_until(lambda: clock_ns[0] >= end_ns, 120.0 + 4 * DURATION_S), graph.logs()
    graph.spin_for(1.5)  # one more /diagnostics report of each node
    assert diagnostics["/anymal_sim"]["friction_changes_applied"] == str(N_CHANGES)
    assert diagnostics["/terrain_manager"]["friction_changes_scheduled"] == str(N_CHANGES)
    assert graph.stop(sim) == 0 and graph.stop(terrain) == 0, graph.logs()
    s, t = json.loads(sim_stats.read_text()), json.loads(tm_stats.read_text())
    assert s["sim_s"] == pytest.approx(DURATION_S + 0.1), graph.logs()
    assert t["friction_changes_scheduled"] == N_CHANGES
    assert s["friction_changes_applied"] == N_CHANGES, (s, graph.logs())
    assert s["friction_changes_superseded"] == 0 and s["friction_changes_refused"] == 0
    assert s["counters"]["late_friction"] == 0


def test_a_schedule_denser_than_the_policy_step_is_refused_at_start_up(tmp_path, run_to_exit):
    schedule = tmp_path / "too_dense.yaml"
    schedule.write_text(
        dense_schedule(constants.PHYSICS_DT_S, 10)
    )  # 5 ms: 4 changes per policy step
    code, out = run_to_exit("terrain_manager", {"condition": str(schedule)})
    assert code == 2 and "cannot start" in out and "policy boundary" in out, out
