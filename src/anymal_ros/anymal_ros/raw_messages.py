"""Publishing on the 200 Hz path: pre-serialized templates and counted publishers."""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile

from anymal_ros.stamps import write_cdr_stamp


class RawTemplate:
    """A message serialized once whose float64 fields are then patched in place.

    Publishing the bytes (`Publisher.publish(bytes)`) skips rclpy's Python-to-C conversion and
    the CDR serialization: on the 200 Hz path that halves the per-message cost. The template
    keeps every string and sequence length of `msg` (joint names, frame ids), so only values
    may change. Field offsets are found by serializing sentinel values, never hard-coded.

    Args:
        msg: the message to serialize (its strings and array lengths are kept).
        fields: name -> attribute path of a float64 array ("position") or a list of scalar
            attribute paths that lie consecutively in the CDR ("pose.pose.position.x", ...).
        stamp: the message starts with a Header (or is a Clock): expose `set_stamp`.

    """

    def __init__(self, msg: Any, fields: dict[str, str | list[str]], stamp: bool = True) -> None:
        from rclpy.serialization import serialize_message

        sentinels: dict[str, list[float]] = {}
        k = 0
        for name, path in fields.items():
            n = len(_get(msg, path)) if isinstance(path, str) else len(path)
            values = [1.2345678901234567e300 * (1.0 + 1e-6 * (k + i)) for i in range(n)]
            k += n
            sentinels[name] = values
            if isinstance(path, str):
                _set(msg, path, values)
            else:
                for p, v in zip(path, values):
                    _set(msg, p, v)
        self.buffer = bytearray(serialize_message(msg))
        self.views: dict[str, np.ndarray] = {}
        for name, values in sentinels.items():
            packed = struct.pack(f"<{len(values)}d", *values)
            offset = self.buffer.find(packed)
            if offset < 0 or self.buffer.find(packed, offset + 1) >= 0:
                raise RuntimeError(f"cannot locate field {name} in the serialized template")
            view = np.frombuffer(self.buffer, dtype=np.float64, count=len(values), offset=offset)
            view[:] = 0.0
            self.views[name] = view
        self._stamped = stamp

    def set_stamp(self, ns: int) -> None:
        write_cdr_stamp(self.buffer, ns)

    def data(self) -> bytes:
        return bytes(self.buffer)


def _get(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj: Any, path: str, value: Any) -> None:
    head, _, last = path.rpartition(".")
    setattr(_get(obj, head) if head else obj, last, value)


class CountedPublisher:
    """A publisher that counts what it sent (the slip test compares this with the bag)."""

    __slots__ = ("count", "publisher", "topic")

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self.topic = self.publisher.topic_name
        self.count = 0

    def publish(self, msg: Any) -> None:
        """Publish a message object or its serialized bytes (see RawTemplate)."""
        self.publisher.publish(msg)
        self.count += 1


def published_counts(*publishers: CountedPublisher) -> dict[str, int]:
    return {p.topic: p.count for p in publishers}
