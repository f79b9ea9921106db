"""Node health shared by the four nodes: /diagnostics and throttled log lines.

One implementation for all nodes (docs/ROS.md, "Diagnostics" and "Logs"): `Diagnostics`
publishes what a node's `collect()` returns once a second of wall time, `LogThrottle` keeps a
flood of bad input from flooding the log, and two helpers turn a node's counters into
diagnostic values.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy.node import Node

from anymal_ros.qos import reliable_qos
from anymal_ros.stamps import steady_clock


class LogThrottle:
    """At most one log line per key every `period_s`, with the count of the lines it held back.

    Bad input can arrive at 200 Hz; a node that logs every occurrence fills its log (3 MB in
    210 s was seen) and hides the first, useful line. The first line of a key is logged at
    once; repeats within the period are counted and the next line that gets out says
    "(N more since last report)". ROS-free: `logger` is anything with `warning(str)` and
    `info(str)` (an rclpy logger, a logging.Logger). The two levels are called from two
    separate lines because rclpy refuses one call site that logs at two severities.
    """

    def __init__(
        self, logger: Any, period_s: float = 10.0, now: Callable[[], float] = time.monotonic
    ) -> None:
        self._logger, self.period_s, self._now = logger, period_s, now
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def _text(self, key: str, text: str) -> str | None:
        """`text` with the held-back count if `key` may log now, else None (and count it)."""
        now = self._now()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._held[key] = self._held.get(key, 0) + 1
            return None
        held = self._held.pop(key, 0)
        self._last[key] = now
        return text + (f" ({held} more since last report)" if held else "")

    def warning(self, key: str, text: str) -> bool:
        """Log a warning unless `key` was logged less than `period_s` ago; True if logged."""
        line = self._text("warning:" + key, text)
        if line is not None:
            self._logger.warning(line)
        return line is not None

    def info(self, key: str, text: str) -> bool:
        """Log an info line unless `key` was logged less than `period_s` ago; True if logged."""
        line = self._text("info:" + key, text)
        if line is not None:
            self._logger.info(line)
        return line is not None

    def bind(self, key: str) -> tuple[Callable[[str], None], Callable[[str], None]]:
        """(warn, info) `str -> None` loggers for one key, e.g. for a TroubleTracker."""
        return (lambda text: self.warning(key, text) and None), (
            lambda text: self.info(key, text) and None
        )

    @property
    def held_back(self) -> int:
        """Lines not logged yet (reported with the next line of their key)."""
        return sum(self._held.values())


# Level of a node's /diagnostics status (diagnostic_msgs/DiagnosticStatus).
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2


class Diagnostics:
    """Publishes one node's health on /diagnostics (diagnostic_msgs/DiagnosticArray).

    Every `period_s` of WALL time (steady clock: health must be reported when sim time stops,
    which is exactly when it matters) `collect()` returns (level, message, key/values); the
    status is named after the node's fully qualified name, so two namespaced robots stay
    apart in rqt_robot_monitor and Foxglove. The header stamp is the node's ROS clock (sim
    time for use_sim_time nodes). The topic is the ROS convention `/diagnostics`, absolute,
    so a diagnostic aggregator sees every robot; it is not recorded into the bag.
    """

    def __init__(
        self,
        node: Node,
        collect: Callable[[], tuple[int, str, dict[str, object]]],
        period_s: float = 1.0,
        topic: str = "/diagnostics",
    ) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self._node, self._collect = node, collect
        self._types = (DiagnosticArray, DiagnosticStatus, KeyValue)
        self.publisher = node.create_publisher(DiagnosticArray, topic, reliable_qos(10))
        self.count = 0
        self._timer = node.create_timer(period_s, self.publish, clock=steady_clock())

    def publish(self) -> None:
        array_t, status_t, kv_t = self._types
        level, message, values = self._collect()
        status = status_t(
            level=bytes([level]),
            name=self._node.get_fully_qualified_name(),
            message=message,
            hardware_id="anymal_c_sim",
            values=[kv_t(key=k, value=_diag_value(v)) for k, v in values.items()],
        )
        array = array_t(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self.publisher.publish(array)
        self.count += 1


def _diag_value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def trouble_values(prefix: str, tracker: Any) -> dict[str, object]:
    """A TroubleTracker as diagnostic key/values: active, bad messages, episodes, reasons."""
    return {
        f"{prefix}.safe_state": tracker.active,
        f"{prefix}.bad_messages": tracker.bad_messages,
        f"{prefix}.episodes": tracker.episodes,
        f"{prefix}.reasons": ",".join(f"{k}:{n}" for k, n in tracker.reasons.most_common(4)),
    }


def percentile_ms(ring: np.ndarray, count: int, q: float, window: int = 256) -> float | None:
    """The q-th percentile of the last `window` of `count` values written into a ring buffer.

    Recent values only: /diagnostics shows the health now, and a percentile over the whole
    ring would cost the node ~1 ms per report.
    """
    n = min(count, ring.shape[0], window)
    if not n:
        return None
    return float(np.percentile(ring[np.arange(count - n, count) % ring.shape[0]], q))


class LatencyRing:
    """Per-event wall times (ms) of a node, the last `size` of them: one ring for every node.

    `record` writes one row (one value per column, e.g. wall and CPU time of a tick);
    `recent_percentile` is what /diagnostics shows (the last 256 rows), `values` what the
    stats file summarizes (every row still in the ring).
    """

    def __init__(self, size: int = 1 << 16, columns: int = 1) -> None:
        self.rows = np.zeros((size, columns))
        self.count = 0

    def record(self, *values_ms: float) -> None:
        self.rows[self.count % self.rows.shape[0]] = values_ms
        self.count += 1

    def values(self, column: int = 0) -> np.ndarray:
        """The rows still in the ring, in slot order (slot = event index modulo size)."""
        return self.rows[: min(self.count, self.rows.shape[0]), column]

    def recent_percentile(self, q: float, column: int = 0) -> float | None:
        return percentile_ms(self.rows[:, column], self.count, q)

    def summary(self, name: str, quantiles: tuple[int, ...] = (50, 99)) -> dict[str, float | None]:
        """{name_p50: ..., name_p99: ...} over `values()` (None before the first event)."""
        values = self.values()
        return {
            f"{name}_p{q}": float(np.percentile(values, q)) if values.size else None
            for q in quantiles
        }
