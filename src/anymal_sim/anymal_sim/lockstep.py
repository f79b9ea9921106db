"""The time grid shared by the ROS nodes: integer-nanosecond sim time, policy ticks, schedules.

ROS-free. Every node derives "which physics step is this message for" and "is this a policy
tick" from the message stamp with these functions, so the lockstep handshake (sim -> actuator
-> sim every 5 ms, controller every 4th step) and the bag analysis agree to the nanosecond.
Sim time is k * PHYSICS_DT_NS with an integer k, never an accumulated float.
"""

from __future__ import annotations

import bisect
from typing import Generic, TypeVar

from anymal_sim import constants as C

PHYSICS_DT_NS: int = round(C.PHYSICS_DT_S * 1e9)
POLICY_DT_NS: int = PHYSICS_DT_NS * C.DECIMATION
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
    return step % C.DECIMATION == 0


def policy_tick_ns(stamp_ns: int) -> int:
    """Start of the policy period that contains `stamp_ns` (the stamp of its joint targets)."""
    return (step_index(stamp_ns) // C.DECIMATION) * POLICY_DT_NS


def seconds_to_ns(t_s: float) -> int:
    return round(t_s * 1e9)


def snap_up_to_policy_grid_ns(stamp_ns: int) -> int:
    """First policy boundary at or after `stamp_ns` (what the sim uses to apply changes).

    Training applies a friction change at the end of the first policy step whose elapsed time
    reaches the change time; on the integer grid that is this boundary.
    """
    n = -(-(stamp_ns - GRID_TOLERANCE_NS) // POLICY_DT_NS)
    return max(n, 0) * POLICY_DT_NS


class StampedQueue(Generic[T]):
    """Values that take effect at a stamp: "command/friction valid from t".

    Publishers may send an item ahead of its effective time (the scenario player and the
    terrain manager do, so a lockstep run is deterministic); `value_at` returns the latest
    item whose stamp is <= now and drops older ones. An item stamped 0 is effective at once.
    """

    def __init__(self, initial: T | None = None, max_pending: int = 64) -> None:
        self.current: T | None = initial
        self.current_ns: int | None = None
        self.max_pending = max_pending
        self._stamps: list[int] = []
        self._values: list[T] = []

    def push(self, effective_ns: int, value: T) -> None:
        """Queue `value` from `effective_ns`; an item with the same stamp replaces it."""
        i = bisect.bisect_left(self._stamps, effective_ns)
        if i < len(self._stamps) and self._stamps[i] == effective_ns:
            self._values[i] = value
            return
        self._stamps.insert(i, effective_ns)
        self._values.insert(i, value)
        if len(self._stamps) > self.max_pending:  # keep the newest; the oldest are due first
            del self._stamps[0], self._values[0]

    def due(self, now_ns: int) -> bool:
        """True if an item becomes effective at or before `now_ns` (not yet taken)."""
        return bool(self._stamps) and self._stamps[0] <= now_ns + GRID_TOLERANCE_NS

    def value_at(self, now_ns: int) -> T | None:
        """Advance to `now_ns` and return the value in force (None if nothing yet)."""
        while self._stamps and self._stamps[0] <= now_ns + GRID_TOLERANCE_NS:
            self.current_ns = self._stamps.pop(0)
            self.current = self._values.pop(0)
        return self.current

    @property
    def pending(self) -> int:
        return len(self._stamps)
