"""Zero-copy readers for the two 200 Hz message types, straight from their CDR bytes (ROS-free).

Deserializing a sensor_msgs/JointState or nav_msgs/Odometry into rclpy message objects costs
17-50 µs of Python per message (nested objects, covariance arrays); the nodes only need the
stamp, the joint names and a few float64 arrays. These functions walk the XCDR1 little-endian
layout (4-byte encapsulation header, then fields aligned to their size relative to byte 4) and
return numpy views into the buffer. Anything else (big-endian, XCDR2, truncated bytes) raises
`InputError`; `tests/ros/test_cdr.py` checks them against rclpy's own deserialization.
"""

from __future__ import annotations

import struct

import numpy as np

from anymal_sim.safety import InputError

_CDR_LE = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE (ROS 2 writes CDR_LE)
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = np.dtype("<f8")


class _Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        if len(data) < 12 or data[0:2] not in _CDR_LE:
            raise InputError("not a little-endian CDR message", "malformed")
        self.data, self.pos = data, 4

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.data):
            raise InputError("truncated CDR message", "malformed")
        (v,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def stamp_ns(self) -> int:
        sec, nsec = _STAMP.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nsec

    def string_span(self) -> tuple[int, int]:
        """(start, end) of a string's bytes (without the NUL); moves past it."""
        n = self.u32()
        start, end = self.pos, self.pos + n
        if n == 0 or end > len(self.data):
            raise InputError("bad CDR string", "malformed")
        self.pos = end
        return start, end - 1

    def f64(self, count: int) -> np.ndarray:
        self.align(8)
        end = self.pos + 8 * count
        if end > len(self.data):
            raise InputError("truncated CDR message", "malformed")
        out = np.frombuffer(self.data, dtype=_F64, count=count, offset=self.pos)
        self.pos = end
        return out

    def f64_sequence(self) -> np.ndarray:
        n = self.u32()
        if n > 10_000:
            raise InputError(f"absurd sequence length {n}", "size")
        return self.f64(n) if n else np.empty(0)


class JointStateView:
    """The fields of a serialized sensor_msgs/JointState (arrays are read-only views)."""

    __slots__ = ("effort", "name_key", "names", "position", "stamp_ns", "velocity")

    def __init__(
        self, data: bytes, known_names: tuple[bytes, tuple[str, ...]] | None = None
    ) -> None:
        r = _Reader(data)
        self.stamp_ns = r.stamp_ns()
        r.string_span()  # frame_id
        count = r.u32()
        if count > 1000:
            raise InputError(f"absurd joint count {count}", "size")
        spans = [r.string_span() for _ in range(count)]
        # Padding bytes between the strings are not initialized by Fast-CDR: compare contents.
        self.name_key = b"\0".join(data[a:b] for a, b in spans)
        if known_names is not None and self.name_key == known_names[0]:
            self.names = known_names[1]  # the usual case: no string decoding at all
        else:
            try:
                self.names = tuple(bytes(data[a:b]).decode() for a, b in spans)
            except UnicodeDecodeError as exc:
                raise InputError("joint names are not UTF-8", "joint_names") from exc
        self.position = r.f64_sequence()
        self.velocity = r.f64_sequence()
        self.effort = r.f64_sequence()


def name_key(names: tuple[str, ...]) -> bytes:
    """The key `JointStateView` compares to skip decoding a known name list."""
    return b"\0".join(n.encode() for n in names)


def odometry_fields(data: bytes) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(stamp_ns, pose [x y z qx qy qz qw], linear (3), angular (3)) of a nav_msgs/Odometry."""
    r = _Reader(data)
    stamp = r.stamp_ns()
    r.string_span()  # header.frame_id
    r.string_span()  # child_frame_id
    pose = r.f64(7)
    r.f64(36)  # pose covariance
    twist = r.f64(6)
    r.f64(36)  # twist covariance: read so that a truncated message is refused
    return stamp, pose, twist[0:3], twist[3:6]
