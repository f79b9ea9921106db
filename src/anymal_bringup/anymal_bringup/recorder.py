"""A rosbag2 recorder inside an rclpy node: every topic, raw CDR, MCAP, via `rosbags`.

Like `ros2 bag record -a --use-sim-time`: it subscribes with raw=True to every topic in the
graph (polled, so late topics are picked up), with the durability its publishers offer (latched
topics are read transient-local), and stores the serialized bytes unchanged with the latest
/clock as the timestamp. Nothing is deserialized on the hot path; each message costs one
callback and one `Writer.write`. /rosout, /parameter_events and /diagnostics (health, not the
experiment) are skipped by default.
"""

from __future__ import annotations

import importlib
import struct
from collections.abc import Callable
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

EXCLUDED_TOPICS: tuple[str, ...] = ("/rosout", "/parameter_events", "/diagnostics")
# Sensor types whose header stamp is the sample time: bag timestamp = header stamp.
SAMPLE_STAMPED_TYPES: tuple[str, ...] = (
    "sensor_msgs/msg/JointState",
    "sensor_msgs/msg/Imu",
    "nav_msgs/msg/Odometry",
)
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time right after the 4-byte CDR header


def message_class(type_name: str) -> type:
    """'sensor_msgs/msg/JointState' -> the rclpy message class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _bag_qos(reliable: bool, latched: bool, depth: int) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


class BagRecorder:
    """Records topics of `node`'s graph into a new rosbag2 (MCAP) at `path`.

    Args:
        node: the node that owns the subscriptions (spun by the caller).
        path: bag directory; must not exist yet.
        depth: subscription depth (large: the recorder may lag behind a 200 Hz burst).
        exclude: topics never recorded.
        on_clock: called with each /clock value in ns (the launcher's scenario player).

    """

    def __init__(
        self,
        node: Node,
        path: str | Path,
        depth: int = 5000,
        exclude: tuple[str, ...] = EXCLUDED_TOPICS,
        on_clock: Callable[[int], None] | None = None,
    ) -> None:
        self.node, self.path, self.depth, self.exclude = node, Path(path), depth, exclude
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.clock_ns = 0
        self.counts: dict[str, int] = {}
        self.last_write_ns = 0
        self._on_clock = on_clock
        self._subs: dict[str, object] = {}
        self._closed = False

    def discover(self) -> list[str]:
        """Subscribe to topics that got a publisher since the last call; return the new ones.

        A topic is subscribed once its first publisher is known, with that publisher's
        durability: a transient-local (latched) topic must be read transient-local, or the
        value published before the recorder joined is lost.
        """
        new = []
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._subs or topic in self.exclude or not types:
                continue
            type_name = types[0]
            try:
                msg_cls = message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                self.node.get_logger().warning(f"recorder: no Python type for {type_name}")
                self._subs[topic] = None
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:  # only readers so far: the publisher's QoS decides, so wait for it
                continue
            latched = any(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
            )
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.depth,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL
                if latched
                else DurabilityPolicy.VOLATILE,
            )
            conn = self.writer.add_connection(
                topic,
                type_name,
                typestore=self.typestore,
                offered_qos_profiles=[_bag_qos(reliable, latched, 10 if latched else 1000)],
            )
            self.counts[topic] = 0
            callback = self._callback(topic, conn, type_name in SAMPLE_STAMPED_TYPES)
            self._subs[topic] = self.node.create_subscription(
                msg_cls, topic, callback, qos, raw=True
            )
            new.append(topic)
        return new

    def unmatched(self) -> list[str]:
        """Subscribed topics whose reader has not matched a writer yet (samples may be lost)."""
        subs = [(t, s) for t, s in self._subs.items() if s is not None]
        return [t for t, s in subs if s.get_publisher_count() < 1]

    def _callback(self, topic: str, conn: object, stamped: bool) -> Callable[[bytes], None]:
        write, counts = self.writer.write, self.counts
        if topic == "/clock":

            def on_clock(data: bytes) -> None:
                sec, nsec = _STAMP.unpack_from(data, 4)
                self.clock_ns = sec * 1_000_000_000 + nsec
                write(conn, self.clock_ns, data)
                counts[topic] += 1
                self.last_write_ns = self.clock_ns
                if self._on_clock is not None:
                    self._on_clock(self.clock_ns)

            return on_clock

        if stamped:

            def on_sample(data: bytes) -> None:
                sec, nsec = _STAMP.unpack_from(data, 4)
                write(conn, sec * 1_000_000_000 + nsec, data)
                counts[topic] += 1

            return on_sample

        def on_message(data: bytes) -> None:
            write(conn, self.clock_ns, data)
            counts[topic] += 1

        return on_message

    @property
    def topics(self) -> list[str]:
        return [t for t, s in self._subs.items() if s is not None]

    def total(self) -> int:
        return sum(self.counts.values())

    def close(self) -> None:
        """Destroy the subscriptions and finalize the bag (metadata.yaml, MCAP footer)."""
        if self._closed:
            return
        self._closed = True
        for sub in self._subs.values():
            if sub is not None:
                self.node.destroy_subscription(sub)
        self.writer.close()
