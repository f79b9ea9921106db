"""terrain_manager alone: latched friction on its schedule, driven by /clock, bad schedules."""

from __future__ import annotations

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import set_stamp
from anymal_sim import constants
from terrain_manager.timeline import resolve_changes

pytestmark = pytest.mark.ros


class ClockDriver:
    def __init__(self, graph, topic: str) -> None:
        self.graph = graph
        self.received: list[np.ndarray] = []
        self.clock_pub = graph.node.create_publisher(Clock, "/clock", reliable_qos(10))
        graph.node.create_subscription(
            Float64MultiArray, topic, lambda m: self.received.append(np.asarray(m.data)),
            latched_qos(10),
        )  # fmt: skip
        self.t_s = 0.0

    def advance_to(self, t_s: float) -> None:
        """Publish /clock every 0.05 s up to t_s (spinning, so the node's timer can fire)."""
        while self.t_s < t_s - 1e-9:
            self.t_s = min(self.t_s + 0.05, t_s)
            msg = Clock()
            set_stamp(msg.clock, round(self.t_s * 1e9))
            self.clock_pub.publish(msg)
            self.graph.spin_for(0.002)
        self.graph.spin_for(0.3)


def test_ri_changes_go_out_lead_s_ahead_latched_for_late_joiners(graph):
    changes = resolve_changes("RI", 60.0, constants.POLICY_DT_S, seed=3)
    proc = graph.start(
        "terrain_manager", "terrain_ri", condition="RI", seed=3, lead_s=0.5,
        friction_topic="/tm/friction", check_period_s=0.02,
    )  # fmt: skip
    drv = ClockDriver(graph, "/tm/friction")
    graph.wait_for_topic("/tm/friction", timeout_s=90.0)
    graph.wait_for_subscriber("/clock")
    assert graph.spin_until(lambda: len(drv.received) >= 1, 20.0), graph.logs()
    first = drv.received[0]
    np.testing.assert_allclose(first, [changes[0].static, changes[0].dynamic,
                                       changes[0].mujoco_mu, 0.0])  # fmt: skip
    t1 = changes[1].time_s
    drv.advance_to(t1 - 0.5 - 0.1)
    assert len(drv.received) == 1  # not yet: more than lead_s before the change
    drv.advance_to(t1 - 0.5 + 0.05)
    assert graph.spin_until(lambda: len(drv.received) >= 2, 10.0), graph.logs()
    second = drv.received[1]
    mu = min(changes[1].static, changes[1].dynamic)
    np.testing.assert_allclose(second, [changes[1].static, changes[1].dynamic, mu, t1])
    late: list[np.ndarray] = []
    graph.node.create_subscription(
        Float64MultiArray, "/tm/friction", lambda m: late.append(np.asarray(m.data)),
        latched_qos(10),
    )  # fmt: skip
    assert graph.spin_until(lambda: len(late) >= 2, 10.0)  # the current and the earlier value
    np.testing.assert_allclose(late[-1], second)
    assert graph.stop(proc) == 0


def test_yaml_schedule_and_fixed_conditions(graph, tmp_path):
    path = tmp_path / "sched.yaml"
    path.write_text(
        "schedule:\n  - {time_s: 0, fi: 0.5}\n  - {time_s: 1.0, static: 0.3, dynamic: 0.1}\n"
    )
    proc = graph.start(
        "terrain_manager", "terrain_yaml", condition=str(path), friction_topic="/tm2/friction",
        lead_s=0.2,
    )  # fmt: skip
    drv = ClockDriver(graph, "/tm2/friction")
    graph.wait_for_topic("/tm2/friction", timeout_s=90.0)
    assert graph.spin_until(lambda: len(drv.received) >= 1, 20.0)
    np.testing.assert_allclose(drv.received[0], [0.5, 0.5, 0.5, 0.0])
    drv.advance_to(1.0)
    assert graph.spin_until(lambda: len(drv.received) >= 2, 10.0)
    np.testing.assert_allclose(drv.received[1], [0.3, 0.1, 0.1, 1.0])
    assert graph.stop(proc) == 0


@pytest.mark.parametrize("condition", ["FI 7", "missing.yaml"])
def test_bad_condition_stops_at_start_up(condition, run_to_exit):
    code, out = run_to_exit("terrain_manager", {"condition": condition})
    assert code == 2 and "cannot start" in out, out
