"""LatencyRing: every node's timing ring keeps the last `size` rows and summarizes them."""

import numpy as np

from anymal_ros.health import LatencyRing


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
