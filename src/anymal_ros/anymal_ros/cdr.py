"""Zero-copy readers for the two 200 Hz message types, straight from their CDR bytes (ROS-free).

Deserializing a sensor_msgs/JointState or nav_msgs/Odometry into rclpy message objects costs
17-50 µs of Python per message (nested objects, covariance arrays); the nodes only need the
stamp, the joint names and a few float64 arrays. These functions walk the XCDR1 little-endian
layout (4-byte encapsulation header, then fields aligned to their size relative to byte 4) and
return numpy views into the buffer. Anything else (big-endian, XCDR2, truncated bytes) raises
`InputError`; `tests/anymal_ros/test_cdr.py` checks them against rclpy's own deserialization.

The usual message (the canonical joint names, the same frame ids as the last one) has a fixed
layout once the frame-id lengths are known, so both readers cache it: one `struct` call checks
every length and name of a JointState (padding is skipped, never compared: Fast-CDR leaves it
uninitialized) and the arrays are views at known offsets; 3x cheaper than walking the fields.
"""

from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np

from anymal_ros.input_validation import InputError
from anymal_ros.stamps import cdr_stamp_ns

_CDR_LE = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE (ROS 2 writes CDR_LE)
_U32 = struct.Struct("<I")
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
        """The Header's stamp (the reader is at byte 4, right after the encapsulation)."""
        self.pos += 8
        return cdr_stamp_ns(self.data)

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
        if known_names is not None and self._fast(data, known_names):
            return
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

    def _fast(self, data: bytes, known_names: tuple[bytes, tuple[str, ...]]) -> bool:
        """Read a message with the known names and full arrays at cached offsets; else False."""
        if len(data) < 16 or data[0:2] not in _CDR_LE:
            return False
        (frame_len,) = _U32.unpack_from(data, 12)
        if not 1 <= frame_len <= 256:
            return False
        layout, expected, offsets, end = _joint_layout(frame_len, known_names[1])
        if len(data) < end or layout.unpack_from(data) != expected:
            return False
        self.stamp_ns = cdr_stamp_ns(data)
        self.name_key, self.names = known_names
        n = len(known_names[1])
        self.position, self.velocity, self.effort = (
            np.frombuffer(data, dtype=_F64, count=n, offset=o) for o in offsets
        )
        return True


class _Layout:
    """Builds a struct format along an XCDR1 walk: pads become 'x', values become fields."""

    def __init__(self) -> None:
        self.fmt, self.pos = ["<4x8x"], 12  # encapsulation, stamp

    def align(self, n: int) -> None:
        pad = (-(self.pos - 4)) % n
        if pad:
            self.fmt.append(f"{pad}x")
            self.pos += pad

    def add(self, code: str, size: int) -> None:
        self.fmt.append(code)
        self.pos += size


@lru_cache(maxsize=64)
def _joint_layout(
    frame_len: int, names: tuple[str, ...]
) -> tuple[struct.Struct, tuple[object, ...], tuple[int, ...], int]:
    """(struct of the lengths and names, their expected values, array offsets, end)."""
    w = _Layout()
    w.add(f"4x{frame_len}x", 4 + frame_len)  # frame_id: length and bytes, not compared
    w.align(4)
    w.add("I", 4)
    expected: list[object] = [len(names)]
    for name in names:
        raw = name.encode() + b"\0"
        w.align(4)
        w.add(f"I{len(raw)}s", 4 + len(raw))
        expected += [len(raw), raw]
    offsets = []
    for _ in range(3):  # position, velocity, effort: one value per joint
        w.align(4)
        w.add("I", 4)
        expected.append(len(names))
        w.align(8)
        offsets.append(w.pos)
        w.add(f"{8 * len(names)}x", 8 * len(names))
    return struct.Struct("".join(w.fmt)), tuple(expected), tuple(offsets), w.pos


def name_key(names: tuple[str, ...]) -> bytes:
    """The key `JointStateView` compares to skip decoding a known name list."""
    return b"\0".join(n.encode() for n in names)


def odometry_fields(data: bytes) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(stamp_ns, pose [x y z qx qy qz qw], linear (3), angular (3)) of a nav_msgs/Odometry."""
    if len(data) >= 16 and data[0:2] in _CDR_LE:
        (frame_len,) = _U32.unpack_from(data, 12)
        child_at = 16 + frame_len + (-(12 + frame_len)) % 4
        if 1 <= frame_len <= 256 and child_at + 4 <= len(data):
            (child_len,) = _U32.unpack_from(data, child_at)
            pose_at = child_at + 4 + child_len
            pose_at += (-(pose_at - 4)) % 8
            twist_at = pose_at + 8 * (7 + 36)
            if 1 <= child_len <= 256 and twist_at + 8 * (6 + 36) <= len(data):
                pose = np.frombuffer(data, dtype=_F64, count=7, offset=pose_at)
                twist = np.frombuffer(data, dtype=_F64, count=6, offset=twist_at)
                return cdr_stamp_ns(data), pose, twist[0:3], twist[3:6]
    r = _Reader(data)
    stamp = r.stamp_ns()
    r.string_span()  # header.frame_id
    r.string_span()  # child_frame_id
    pose = r.f64(7)
    r.f64(36)  # pose covariance
    twist = r.f64(6)
    r.f64(36)  # twist covariance: read so that a truncated message is refused
    return stamp, pose, twist[0:3], twist[3:6]
