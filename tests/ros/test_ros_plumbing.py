"""The shared node plumbing without a graph: stamped queues, log throttling, the reset gate."""

from __future__ import annotations

import pytest

from anymal_ros.health import LogThrottle
from anymal_ros.input_validation import ResetGate, reset_frame_id, reset_reason
from anymal_ros.params import StartupError
from anymal_sim import lockstep
from terrain_manager.node import check_deliverable
from terrain_manager.timeline import FrictionChange


def test_a_dense_schedule_is_applied_item_by_item_and_nothing_due_is_dropped():
    q: lockstep.StampedQueue[int] = lockstep.StampedQueue(-1)
    for i in range(150):  # a 20 ms schedule sent all at once (it was cut to the newest 64)
        assert q.push(i * lockstep.POLICY_DT_NS, i)
    seen = [q.value_at(i * lockstep.POLICY_DT_NS) for i in range(150)]
    assert seen == list(range(150))
    assert (q.applied, q.superseded, q.refused, q.pending) == (150, 0, 0, 0)


def test_a_full_queue_refuses_the_new_item_and_counts_it():
    q: lockstep.StampedQueue[int] = lockstep.StampedQueue(max_pending=2)
    dt = lockstep.POLICY_DT_NS
    assert q.push(dt, 1) and q.push(2 * dt, 2)
    assert not q.push(3 * dt, 3)  # refused, counted; the item due next is kept
    assert q.refused == 1 and q.value_at(dt) == 1


def test_items_due_together_count_the_skipped_ones_as_superseded():
    q: lockstep.StampedQueue[str] = lockstep.StampedQueue()
    q.push(lockstep.seconds_to_ns(1.0), "a")
    q.push(lockstep.seconds_to_ns(1.5), "b")
    assert q.value_at(lockstep.seconds_to_ns(2.0)) == "b"
    assert (q.applied, q.superseded) == (1, 1)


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


def test_reset_gate_accepts_only_the_sessions_events_once_each():
    gate = ResetGate()
    assert gate.check(reset_frame_id("fall", "abc"), 100) is not None  # no session yet
    gate.set_session("abc")
    assert gate.check("fall", 100) is not None  # no token: a forged or foreign event
    assert gate.check(reset_frame_id("fall", "xyz"), 100) is not None
    assert gate.check(reset_frame_id("fall", "abc"), 100) is None
    assert gate.check(reset_frame_id("fall", "abc"), 100) is not None  # a replay
    assert gate.check(reset_frame_id("service", "abc"), 200) is None
    assert (gate.accepted, gate.refused) == (2, 4)
    assert reset_reason(reset_frame_id("service", "abc")) == "service"
    assert reset_reason("fall") == "fall"


def test_schedules_the_sim_cannot_apply_change_by_change_are_refused():
    every_20ms = [FrictionChange(i * 0.02, 0.5, 0.5) for i in range(150)]
    check_deliverable(every_20ms, window_s=2.02, depth=1000)  # fine
    with pytest.raises(StartupError, match="same 20 ms policy boundary"):
        check_deliverable([FrictionChange(i * 0.01, 0.5, 0.5) for i in range(5)], 2.0, 1000)
    with pytest.raises(StartupError, match="more than history_depth = 10"):
        check_deliverable(every_20ms, window_s=2.02, depth=10)
