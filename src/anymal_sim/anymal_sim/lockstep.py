"""The time grid shared by the ROS nodes: integer-nanosecond sim time, policy ticks, schedules.

ROS-free. Every node derives "which physics step is this message for" and "is this a policy
tick" from the message stamp with these functions, so the lockstep handshake (sim -> actuator
-> sim every 5 ms, controller every 4th step) and the bag analysis agree to the nanosecond.
Sim time is k * PHYSICS_DT_NS with an integer k, never an accumulated float.
"""

from __future__ import annotations

import bisect
from typing import Generic, TypeVar

from anymal_sim import constants

PHYSICS_DT_NS: int = round(constants.PHYSICS_DT_S * 1e9)
POLICY_DT_NS: int = PHYSICS_DT_NS * constants.DECIMATION
# Stamps within this of a grid point count as on it (float seconds -> ns round-off).
GRID_TOLERANCE_NS: int = 1_000
# How far ahead (sim s) schedules announce a change (/cmd_vel, /friction). In lockstep the sim
# runs at 3-5x real time when idle, so this is only ~0.5 s of wall time for the sender to be
# scheduled; an item that arrives after its time is counted and logged as late by its reader.
SCHEDULE_LEAD_S: float = 2.0

T = TypeVar("T")


def step_stamp_ns(step: int) -> int:
    """Sim time of physics step `step`."""
    return step * PHYSICS_DT_NS


def step_index(stamp_ns: int) -> int:
    """Physics step whose sim time is nearest to `stamp_ns`."""
    return (stamp_ns + PHYSICS_DT_NS // 2) // PHYSICS_DT_NS


def is_policy_step(step: int) -> bool:
    """True on the steps where the controller acts (every DECIMATION-th physics step)."""
    return step % constants.DECIMATION == 0


def policy_tick_ns(stamp_ns: int) -> int:
    """Start of the policy period that contains `stamp_ns` (the stamp of its joint targets)."""
    return (step_index(stamp_ns) // constants.DECIMATION) * POLICY_DT_NS


def seconds_to_ns(t_s: float) -> int:
    return round(t_s * 1e9)


def snap_up_to_policy_grid_ns(stamp_ns: int) -> int:
    """First policy boundary at or after `stamp_ns` (what the sim uses to apply changes).

    Training applies a friction change at the end of the first policy step whose elapsed time
    reaches the change time; on the integer grid that is this boundary.
    """
    n = -(-(stamp_ns - GRID_TOLERANCE_NS) // POLICY_DT_NS)
    return max(n, 0) * POLICY_DT_NS


# A stamped queue holds at most this many pending items: a 20 ms schedule sent 2 s ahead is
# 100 items, so this is room for a schedule 100x denser than anything the grid can apply.
MAX_PENDING: int = 10_000


class StampedQueue(Generic[T]):
    """Values that take effect at a stamp: "command/friction valid from t".

    Publishers may send an item ahead of its effective time (the scenario player and the
    terrain manager do, so a lockstep run is deterministic); `value_at` returns the latest
    item whose stamp is <= now. An item stamped 0 is effective at once. Nothing is dropped
    silently: an item pushed into a full queue is refused (`push` returns False, counted in
    `refused`), and an item that becomes due together with a later one, so that it is never
    in force, is counted in `superseded`; `applied` counts the items that came into force.
    """

    def __init__(self, initial: T | None = None, max_pending: int = MAX_PENDING) -> None:
        self.current: T | None = initial
        self.current_ns: int | None = None
        self.max_pending = max_pending
        self.applied = 0
        self.superseded = 0
        self.refused = 0
        self._stamps: list[int] = []
        self._values: list[T] = []

    def push(self, effective_ns: int, value: T) -> bool:
        """Queue `value` from `effective_ns` (the same stamp replaces); False if full."""
        i = bisect.bisect_left(self._stamps, effective_ns)
        if i < len(self._stamps) and self._stamps[i] == effective_ns:
            self._values[i] = value
            return True
        if len(self._stamps) >= self.max_pending:
            self.refused += 1
            return False
        self._stamps.insert(i, effective_ns)
        self._values.insert(i, value)
        return True

    def due(self, now_ns: int) -> bool:
        """True if an item becomes effective at or before `now_ns` (not yet taken)."""
        return bool(self._stamps) and self._stamps[0] <= now_ns + GRID_TOLERANCE_NS

    def value_at(self, now_ns: int) -> T | None:
        """Advance to `now_ns` and return the value in force (None if nothing yet)."""
        n = bisect.bisect_right(self._stamps, now_ns + GRID_TOLERANCE_NS)
        if n:
            self.current_ns, self.current = self._stamps[n - 1], self._values[n - 1]
            del self._stamps[:n], self._values[:n]
            self.applied += 1
            self.superseded += n - 1
        return self.current

    @property
    def pending(self) -> int:
        return len(self._stamps)
