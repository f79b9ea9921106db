"""terrain_manager node: publishes the ground friction on a schedule, latched.

`condition` is an FI name (0.0/0.1/0.5/1.0), RR (one draw per run), RI (redrawn every
U(5, 10) s, resolved with the training sampler) or the path of a friction schedule YAML.
Each change goes out on /friction as std_msgs/Float64MultiArray
[static, dynamic, mujoco_mu, effective_time_s] `lead_s` of sim time BEFORE it takes effect;
the simulator applies it at the first policy boundary >= effective_time_s, so a lockstep run
changes friction at the same step however the processes are scheduled, as long as the message
arrives within lead_s (the sim counts a later one as `late_friction`). The topic is reliable +
transient-local with depth `history_depth`: a late joiner (the recorder, a restarted sim) gets
the value in force plus every pending one. A schedule the stack cannot deliver completely is
refused at start-up: two changes that fall on the same policy boundary (the sim applies
friction every 20 ms, as training does), or more changes within lead_s than history_depth.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from anymal_ros.health import DIAG_OK, Diagnostics
from anymal_ros.params import StartupError, declare_params
from anymal_ros.qos import latched_qos
from anymal_ros.raw_messages import CountedPublisher, published_counts
from anymal_ros.spin import spin_node
from anymal_sim import constants, lockstep
from anymal_sim.state_messages import friction_layout
from terrain_manager.timeline import FrictionChange, resolve_changes


class TerrainManagerNode(Node):
    """Friction schedule player on sim time (use_sim_time: true)."""

    def __init__(self) -> None:
        super().__init__("terrain_manager")
        p = declare_params(
            self,
            {
                "condition": ("RI", "0.0 | 0.1 | 0.5 | 1.0 | RR | RI | path/to/schedule.yaml"),
                "seed": (0, "RR/RI draws"),
                "horizon_s": (600.0, "how far ahead RI is resolved (sim s)"),
                "random_range": ([0.0, 1.0], "RR/RI static and dynamic coefficient range"),
                "ri_interval_s": ([5.0, 10.0], "RI redraw interval range (s)"),
                "lead_s": (
                    lockstep.SCHEDULE_LEAD_S,
                    "publish each change this long (sim s) early",
                ),
                "check_period_s": (0.02, "sim-time period of the schedule check"),
                "friction_topic": ("friction", "std_msgs/Float64MultiArray out (latched)"),
                "history_depth": (1000, "transient-local depth (current + pending values)"),
                "stats_file": ("", "write counters as JSON here at exit"),
                "executor": ("events", "events | single"),
            },
        )
        self.stats_file = p.stats_file
        self.executor_kind = p.executor
        self.p = p
        try:
            self.changes = resolve_changes(
                p.condition,
                p.horizon_s,
                constants.POLICY_DT_S,
                p.seed,
                tuple(p.random_range),
                tuple(p.ri_interval_s),
            )
        except ValueError as exc:
            raise StartupError(f"friction condition {p.condition!r}: {exc}") from exc
        if p.lead_s < 0 or p.check_period_s <= 0:
            raise StartupError("lead_s must be >= 0 and check_period_s > 0")
        check_deliverable(self.changes, p.lead_s + p.check_period_s, p.history_depth)
        self.pub = CountedPublisher(
            self, Float64MultiArray, p.friction_topic, latched_qos(p.history_depth)
        )
        self.msg = Float64MultiArray()
        self.msg.layout.dim = friction_layout()
        self._next = 0
        self._publish_due(0.0)
        self.create_timer(p.check_period_s, self._on_timer)  # ROS clock: sim time
        self.diagnostics = Diagnostics(self, self._diagnostics)
        summary = ", ".join(f"{c.time_s:g} s: {c.mujoco_mu:.2f}" for c in self.changes[:6])
        more = f" (+{len(self.changes) - 6} more)" if len(self.changes) > 6 else ""
        self.get_logger().info(f"condition {p.condition}: mu {summary}{more}")

    def _on_timer(self) -> None:
        self._publish_due(self.get_clock().now().nanoseconds * 1e-9)

    def _publish_due(self, now_s: float) -> None:
        """Publish every change whose effective time is within lead_s of `now_s`."""
        while self._next < len(self.changes):
            change: FrictionChange = self.changes[self._next]
            if change.time_s - self.p.lead_s > now_s + 1e-9:
                return
            values = [change.static, change.dynamic, change.mujoco_mu, change.time_s]
            self.msg.data = np.asarray(values, dtype=np.float64)
            self.pub.publish(self.msg)
            self._next += 1

    def stats(self) -> dict[str, object]:
        return {
            "node": self.get_name(),
            "published": published_counts(self.pub),
            "friction_changes_scheduled": self._next,
            "changes": [[c.time_s, c.static, c.dynamic, c.mujoco_mu] for c in self.changes],
        }

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        """/diagnostics: changes sent so far and the next one (anymal_ros.health)."""
        nxt = self.changes[self._next] if self._next < len(self.changes) else None
        values: dict[str, object] = {
            "sim_s": self.get_clock().now().nanoseconds * 1e-9,
            "friction_changes_scheduled": self._next,
            "friction_changes_total": len(self.changes),
            "next_change_s": "" if nxt is None else nxt.time_s,
        }
        return DIAG_OK, f"condition {self.p.condition}", values


def check_deliverable(changes: list[FrictionChange], window_s: float, depth: int) -> None:
    """Refuse (StartupError) a schedule that the sim could not apply change by change.

    The sim applies friction at the first policy boundary at or after a change's time, so two
    changes on one boundary would leave the first never in force; and every change sent ahead
    (up to lead_s, plus one timer period) must fit into the latched history, or a late joiner
    (the sim itself, the recorder) would miss it.
    """
    boundaries = [
        lockstep.snap_up_to_policy_grid_ns(lockstep.seconds_to_ns(c.time_s)) for c in changes
    ]
    for a, b, c in zip(boundaries, boundaries[1:], changes[1:]):
        if b == a:
            raise StartupError(
                f"friction change at t={c.time_s:g} s falls on the same "
                f"{constants.POLICY_DT_S * 1e3:g} ms"
                " policy boundary as the one before it; the simulator applies friction once per"
                " policy step, so changes must be at least one policy step apart"
            )
    times = np.array([c.time_s for c in changes])
    in_window = np.searchsorted(times, times + window_s, side="right") - np.arange(times.size)
    if times.size and int(in_window.max()) > depth:
        raise StartupError(
            f"{int(in_window.max())} friction changes fall within lead_s + check_period_s = "
            f"{window_s:g} s, more than history_depth = {depth}; raise history_depth (and the "
            "simulator's friction_depth)"
        )


def main(args: list[str] | None = None) -> None:
    """Run the terrain manager until Ctrl-C; exit code 2 on a bad condition or schedule."""
    raise SystemExit(spin_node(TerrainManagerNode, args))


if __name__ == "__main__":
    main()
