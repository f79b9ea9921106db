"""Time stamps: builtin_interfaces/Time <-> int nanoseconds, the CDR stamp reader, wall clock.

ROS-free (rclpy only inside `steady_clock`). The one place a stamp is decoded: message objects
through `stamp_ns`, serialized messages (every stamped message starts with a Header, or is a
rosgraph_msgs/Clock) through `cdr_stamp_ns` / `cdr_stamp`.
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rclpy.clock import Clock

_CDR_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time right after the encapsulation header


def steady_clock() -> Clock:
    """Wall-clock (monotonic) time for watchdogs: they must fire even when sim time stops."""
    from rclpy.clock import Clock, ClockType  # here: the stamp helpers stay ROS-free

    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> int nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp: Any, ns: int) -> None:
    """Write int nanoseconds into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def cdr_stamp(data: bytes | bytearray | memoryview) -> tuple[int, int]:
    """(sec, nanosec) of a serialized message that starts with a Header or a Time."""
    return _CDR_STAMP.unpack_from(data, 4)


def cdr_stamp_ns(data: bytes | bytearray | memoryview) -> int:
    """The stamp (int nanoseconds) of a serialized message that starts with a Header or a Time."""
    sec, nanosec = _CDR_STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def write_cdr_stamp(buffer: bytearray, ns: int) -> None:
    """Write int nanoseconds into the leading stamp of a serialized message, in place."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    _CDR_STAMP.pack_into(buffer, 4, sec, nanosec)
