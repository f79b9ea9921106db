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

    The simulator's start gate is the same gate: its links are its own endpoints, `settle_s`
    of wall time pass between "matched" and opening, and after `timeout_s` it opens anyway.

    Args:
        node: the node whose timer polls the links (steady clock, every `period_s`).
        links: (description, count function, required count); a count of 0 is no link.
        open_inputs: called once, when the gate opens.
        period_s: polling period (wall s).
        warn_every_s: period of the "still waiting" warning (wall s).
        settle_s: wall time between all links matched and opening.
        timeout_s: open anyway (with a warning) after this wall time; None = wait forever.
        action: what the node does once open, for its log lines.

    """

    def __init__(
        self,
        node: Node,
        links: list[tuple[str, Callable[[], int], int]],
        open_inputs: Callable[[], None],
        period_s: float = 0.02,
        warn_every_s: float = 10.0,
        settle_s: float = 0.0,
        timeout_s: float | None = None,
        action: str = "subscribing to the state",
    ) -> None:
        self._node, self._open_inputs = node, open_inputs
        self._links = [link for link in links if link[2] > 0]
        self._warn_every_s, self._settle_s, self._timeout_s = warn_every_s, settle_s, timeout_s
        self._action = action
        self._started = self._last_warn = time.monotonic()
        self._matched_at: float | None = None
        self.is_open = False
        self._timer = node.create_timer(period_s, self._poll, clock=steady_clock())
        self._poll()

    def missing(self) -> list[str]:
        return [f"{what} ({count()}/{n})" for what, count, n in self._links if count() < n]

    def _poll(self) -> None:
        if self.is_open:
            return
        now = time.monotonic()
        if self._matched_at is None:
            missing = self.missing()
            if not missing:
                self._matched_at = now
            elif self._timeout_s is not None and now - self._started > self._timeout_s:
                self._node.get_logger().warning(
                    f"links not matched after {self._timeout_s:g} s ({', '.join(missing)}); "
                    f"{self._action} anyway"
                )
                self._matched_at = now - self._settle_s
            elif now - self._last_warn >= self._warn_every_s:
                self._last_warn = now
                self._node.get_logger().warning(
                    f"not {self._action} yet: waiting {now - self._started:.0f} s for "
                    + ", ".join(missing)
                )
        if self._matched_at is not None and now - self._matched_at >= self._settle_s:
            self.is_open = True
            self._timer.cancel()
            self._open_inputs()
