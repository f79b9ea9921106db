"""The controller's velocity command: /cmd_vel read for teleop and schedules alike.

`CommandInput` subscribes to /cmd_vel twice (volatile and transient-local, docs/DECISIONS.md
R16), validates and clips each command, and queues it "valid from its stamp" (TwistStamped) or
from now (Twist, or a TwistStamped stamped far ahead of sim time, i.e. with a wall clock). The
node asks `at(t_ns)` for the command of a tick and keeps `latest_state_ns` / `last_tick_ns`
up to date, from which late and far-future commands are recognised.
"""

from __future__ import annotations

from collections import deque
from functools import partial
from types import SimpleNamespace

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from anymal_ros.health import LogThrottle
from anymal_ros.input_validation import InputError, TroubleTracker, check_vector
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.stamps import stamp_ns
from anymal_sim import lockstep


class CommandInput:
    """Velocity commands in, the command in force at a tick out (see the module docstring).

    Args:
        node: the controller node (owns the subscriptions).
        p: its parameters (read on every use: the limits are live parameters).
        counters: the node's counters (`cmd_vel_received`, `late_cmd_vel`,
            `cmd_vel_far_future` are incremented here).
        log: the node's throttled logger.
        trouble: the cmd_vel TroubleTracker (invalid or stale commands).

    """

    def __init__(
        self,
        node: Node,
        p: SimpleNamespace,
        counters: dict[str, int],
        log: LogThrottle,
        trouble: TroubleTracker,
    ) -> None:
        self.p, self.counters, self.log, self.trouble = p, counters, log, trouble
        self.queue: lockstep.StampedQueue[np.ndarray] = lockstep.StampedQueue(np.zeros(3))
        self.latest_state_ns = 0  # newest joint-state stamp (sim time), set by the node
        self.last_tick_ns: int | None = None  # stamp of the last tick answered, by the node
        self._received_at_ns = 0  # sim time a plain Twist arrived (cmd_vel_timeout_s)
        self._type = TwistStamped if p.cmd_vel_stamped else Twist
        depth = p.cmd_vel_depth
        self._seen: tuple[deque[bytes], deque[bytes]] = (deque(maxlen=depth), deque(maxlen=depth))
        for i, qos in enumerate((reliable_qos(depth), latched_qos(depth))):
            node.create_subscription(
                self._type, p.cmd_vel_topic, partial(self._on_raw, i), qos, raw=True
            )

    def _on_raw(self, which: int, data: bytes) -> None:
        """One /cmd_vel sample from the volatile (0) or the transient-local (1) subscription.

        Teleop tools publish volatile with the default QoS, which a transient-local reader
        cannot match; the scenario player publishes transient-local ahead of time, and only a
        transient-local reader gets what it sent before the reader joined. Both subscriptions
        match a transient-local writer, so its samples arrive twice: a sample equal to one
        seen on the other subscription (among the last cmd_vel_depth) is that copy and is
        dropped (an identical sample would have the same effect anyway; dropping it keeps
        the counters exact).
        """
        other = self._seen[1 - which]
        if data in other:
            other.remove(data)
            return
        self._seen[which].append(data)
        self.counters["cmd_vel_received"] += 1
        self._on_msg(deserialize_message(data, self._type))

    def _on_msg(self, msg: Twist | TwistStamped) -> None:
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        cmd = np.array([twist.linear.x, twist.linear.y, twist.angular.z])
        try:
            check_vector(cmd, 3, self.p.absurd_cmd, "cmd_vel")
        except InputError as exc:
            self.trouble.report(str(exc), exc.kind)
            cmd = np.zeros(3)
        else:
            self.trouble.clear()
            lim = np.asarray(self.p.cmd_limits)
            cmd = np.clip(cmd, -lim, lim)
        if not isinstance(msg, TwistStamped):
            self.queue.push(0, cmd)
            self._received_at_ns = self.latest_state_ns
            return
        valid_from_ns = self._valid_from_ns(msg)
        last_tick_ns = self.last_tick_ns
        if last_tick_ns is not None and 0 < valid_from_ns <= last_tick_ns:
            # The tick at valid_from already ran with the old command: the run no longer
            # follows the scenario to the tick (a lockstep run is not reproducible).
            self.counters["late_cmd_vel"] += 1
            self.log.warning(
                "late_cmd_vel",
                f"cmd_vel valid from t={valid_from_ns * 1e-9:.3f} s arrived after the tick "
                f"at t={last_tick_ns * 1e-9:.3f} s; using it from the next tick",
            )
        self.queue.push(valid_from_ns, cmd)

    def _valid_from_ns(self, msg: TwistStamped) -> int:
        """The command's stamp, or 0 (now) if it is far ahead of sim time.

        A teleop tool that stamps with its wall clock (ROS 2 Jazzy teleop_twist_keyboard with
        `stamped: true` and no sim time) sends stamps ~1.7e9 s ahead of sim time: "valid from
        its stamp" would mean never. A schedule is sent `lockstep.SCHEDULE_LEAD_S` ahead.
        """
        valid_from_ns = stamp_ns(msg.header.stamp)
        if valid_from_ns - self.latest_state_ns <= lockstep.seconds_to_ns(
            self.p.cmd_vel_max_lead_s
        ):
            return valid_from_ns
        self.counters["cmd_vel_far_future"] += 1
        self.log.warning(
            "cmd_vel_far_future",
            f"cmd_vel stamped {valid_from_ns * 1e-9:.3f} s, more than cmd_vel_max_lead_s ahead "
            f"of sim time {self.latest_state_ns * 1e-9:.3f} s (a wall-clock stamp?): applied "
            "from the next tick",
        )
        return 0

    def at(self, t_ns: int) -> np.ndarray:
        """The command in force at tick `t_ns` (zero if older than cmd_vel_timeout_s)."""
        cmd = self.queue.value_at(t_ns)
        timeout = self.p.cmd_vel_timeout_s
        if timeout > 0:
            since = self.queue.current_ns if self.p.cmd_vel_stamped else self._received_at_ns
            if self.queue.current_ns is None or t_ns - (since or 0) > lockstep.seconds_to_ns(
                timeout
            ):
                self.trouble.report("no recent velocity command", "stale")
                return np.zeros(3)
        return cmd
