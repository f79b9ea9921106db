"""The lockstep time grid and the stamped queues every node applies its inputs from."""

from __future__ import annotations

import pytest

from anymal_sim import lockstep


def test_grid_is_integer_nanoseconds_and_policy_ticks_every_fourth_step():
    assert lockstep.PHYSICS_DT_NS == 5_000_000 and lockstep.POLICY_DT_NS == 20_000_000
    assert lockstep.step_index(lockstep.step_stamp_ns(123_457)) == 123_457
    assert lockstep.step_index(lockstep.step_stamp_ns(10) + 2_000_000) == 10  # nearest step
    ticks = [k for k in range(12) if lockstep.is_policy_step(k)]
    assert ticks == [0, 4, 8]
    assert lockstep.policy_tick_ns(lockstep.step_stamp_ns(7)) == lockstep.step_stamp_ns(4)


@pytest.mark.parametrize(
    ("t_s", "expected_s"), [(0.0, 0.0), (5.22, 5.22), (5.21, 5.22), (5.2200001, 5.22), (10, 10.0)]
)
def test_changes_snap_up_to_the_next_policy_boundary(t_s, expected_s):
    assert lockstep.snap_up_to_policy_grid_ns(
        lockstep.seconds_to_ns(t_s)
    ) == lockstep.seconds_to_ns(expected_s)


def test_stamped_queue_applies_items_from_their_stamp_and_keeps_the_latest():
    q: lockstep.StampedQueue[str] = lockstep.StampedQueue("init")
    q.push(lockstep.seconds_to_ns(1.0), "a")
    q.push(lockstep.seconds_to_ns(2.0), "b")
    q.push(lockstep.seconds_to_ns(1.5), "c")  # out of order is fine
    assert q.value_at(lockstep.seconds_to_ns(0.99)) == "init"
    assert q.due(lockstep.seconds_to_ns(1.0)) and q.value_at(lockstep.seconds_to_ns(1.0)) == "a"
    assert q.value_at(lockstep.seconds_to_ns(1.7)) == "c"
    assert q.value_at(lockstep.seconds_to_ns(5.0)) == "b" and q.pending == 0
    q.push(0, "now")  # stamp 0: effective at once
    assert q.value_at(lockstep.seconds_to_ns(5.0)) == "now"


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
