"""Node health: throttled log lines and the latency ring every node keeps."""

from __future__ import annotations

import numpy as np

from anymal_ros.health import LatencyRing, LogThrottle


class ListLogger:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, text: str) -> None:
        self.lines.append("W " + text)

    def info(self, text: str) -> None:
        self.lines.append("I " + text)


def test_log_throttle_logs_one_line_per_key_and_period_with_the_count():
    clock = [0.0]
    logger = ListLogger()
    log = LogThrottle(logger, period_s=10.0, now=lambda: clock[0])
    for i in range(20_000):  # 100 s of a 200 Hz flood
        clock[0] = i * 0.005
        log.warning("late", f"late #{i}")
        log.info("late", "recovered")
    assert len(logger.lines) == 20  # 10 periods x (one warning + one info)
    assert logger.lines[2] == "W late #2000 (1999 more since last report)"
    assert log.held_back == 2 * 1999


def test_rows_wrap_and_values_are_what_is_still_in_the_ring():
    ring = LatencyRing(size=4, columns=2)
    for k in range(6):
        ring.record(float(k), 10.0 + k)
    assert ring.count == 6
    assert ring.values(0).tolist() == [4.0, 5.0, 2.0, 3.0]  # slot = event index % size
    assert ring.values(1).tolist() == [14.0, 15.0, 12.0, 13.0]


def test_summary_and_recent_percentile():
    ring = LatencyRing(size=1024)
    assert ring.summary("x_ms") == {"x_ms_p50": None, "x_ms_p99": None}
    assert ring.recent_percentile(99) is None
    for v in range(101):
        ring.record(float(v))
    assert ring.summary("x_ms")["x_ms_p50"] == 50.0
    assert ring.recent_percentile(50) == float(np.percentile(np.arange(101.0), 50))
