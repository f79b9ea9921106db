"""The start gate: open a node's inputs only once its lockstep links are matched in DDS."""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.node import Node

from anymal_ros.stamps import steady_clock


class MatchGate:
    """Call `open_inputs` only once this node's lockstep links are matched in DDS.

    The sim starts stepping when its own readers are matched, so a node must not subscribe to
    the sim's state before its own links are up: a reliable, volatile sample written before
    its writer has matched a reader (or before the reader has matched the writer) is never
    delivered, and the tick it carried times out into a safe state. Each link is
    (description, count function, required count), e.g. a publisher's
    `get_subscription_count` (writer side) or a subscription's `get_publisher_count`.
    While a link is missing the node logs, every `warn_every_s`, which one it waits for.
    """

    def __init__(
        self,
        node: Node,
        links: list[tuple[str, Callable[[], int], int]],
        open_inputs: Callable[[], None],
        period_s: float = 0.02,
        warn_every_s: float = 10.0,
    ) -> None:
        self._node, self._open_inputs = node, open_inputs
        self._links = [link for link in links if link[2] > 0]
        self._warn_every_s = warn_every_s
        self._started = self._last_warn = time.monotonic()
        self.is_open = False
        self._timer = node.create_timer(period_s, self._poll, clock=steady_clock())
        self._poll()

    def missing(self) -> list[str]:
        return [f"{what} ({count()}/{n})" for what, count, n in self._links if count() < n]

    def _poll(self) -> None:
        if self.is_open:
            return
        missing = self.missing()
        if not missing:
            self.is_open = True
            self._timer.cancel()
            self._open_inputs()
            return
        now = time.monotonic()
        if now - self._last_warn >= self._warn_every_s:
            self._last_warn = now
            self._node.get_logger().warning(
                f"not subscribing to the state yet: waiting {now - self._started:.0f} s for "
                + ", ".join(missing)
            )
