"""A rosbag2 recorder inside an rclpy node: every topic, raw CDR, MCAP, via `rosbags`.

Like `ros2 bag record -a --use-sim-time`: it subscribes with raw=True to every topic in the
graph (polled, so late topics are picked up), with the durability its publishers offer (latched
topics are read transient-local), and stores the serialized bytes unchanged with the latest
/clock as the timestamp. Nothing is deserialized on the hot path; each message costs one
callback and one `Writer.write`. /rosout, /parameter_events and /diagnostics (health, not the
experiment) are skipped by default.

Hostile input never stops a recording: a header stamp that is not a valid bag time (negative,
nanosec >= 1e9, a message too short to hold one) is recorded at the latest /clock instead and
counted in `bad_stamps`; a type the bag's type store does not know (or that has no Python
class) is skipped and listed in `skipped_types`; a topic carrying several types is recorded
per type; publishers of other nodes are listed in `foreign_publishers`, so the launcher's
integrity check knows which counts it can compare exactly. `flush()` writes the pending MCAP
chunk to disk, so a killed run loses at most the last flush interval (`anymal_analyze
--repair` rebuilds the footer and metadata.yaml).
"""

from __future__ import annotations

import importlib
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

from anymal_ros.stamps import cdr_stamp

EXCLUDED_TOPICS: tuple[str, ...] = ("/rosout", "/parameter_events", "/diagnostics")
# Sensor types whose header stamp is the sample time: bag timestamp = header stamp.
SAMPLE_STAMPED_TYPES: tuple[str, ...] = (
    "sensor_msgs/msg/JointState",
    "sensor_msgs/msg/Imu",
    "nav_msgs/msg/Odometry",
)
_NS_PER_S = 1_000_000_000
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint whose node is not known yet


def stamp_ns(data: bytes) -> int | None:
    """The leading header stamp of a CDR message in ns, None if it is no valid bag time."""
    if len(data) < 12:  # 4-byte CDR header + builtin_interfaces/Time
        return None
    sec, nsec = cdr_stamp(data)
    if sec < 0 or nsec >= _NS_PER_S:
        return None
    return sec * _NS_PER_S + nsec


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
        own_nodes: node names of the project's graph; other publishers are "foreign".

    """

    def __init__(
        self,
        node: Node,
        path: str | Path,
        depth: int = 5000,
        exclude: tuple[str, ...] = EXCLUDED_TOPICS,
        on_clock: Callable[[int], None] | None = None,
        own_nodes: tuple[str, ...] = (),
    ) -> None:
        self.node, self.path, self.depth, self.exclude = node, Path(path), depth, exclude
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.clock_ns = 0
        self.counts: dict[str, int] = {}
        self.last_write_ns = 0
        self._on_clock = on_clock
        self._subs: dict[tuple[str, str], object] = {}  # None: skipped
        self._active: dict[str, str] = {}  # topic -> the type subscribed
        self._closed = False
        self.own_nodes = own_nodes
        self.bad_stamps: dict[str, int] = {}
        self.skipped_types: dict[str, list[str]] = {}
        self.callback_errors: dict[str, int] = {}
        self.own_types: dict[str, str] = {}
        self.foreign_publishers: dict[str, list[str]] = {}

    def discover(self, foreign: bool = True) -> list[str]:
        """Subscribe to topics that got a publisher since the last call; return the new ones.

        A topic is subscribed once its first publisher is known, with that publisher's
        durability: a transient-local (latched) topic must be read transient-local, or the
        value published before the recorder joined is lost. The middleware reads one type per
        topic in a process, so a topic the project publishes is read with the project's type;
        `foreign=False` (while the graph starts) leaves topics with only other publishers for
        later, so another participant cannot claim a project topic with its type first.
        """
        new = []
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.exclude:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            unnamed = any(i.node_name == UNKNOWN_NODE for i in infos)  # not discovered yet
            self._note_publishers(topic, [i for i in infos if i.node_name != UNKNOWN_NODE])
            if topic in self._active:
                self._skip_others(topic, types, self._active[topic])
                continue
            own = self.own_types.get(topic)
            if own is None and (unnamed or not foreign):
                continue
            type_name = own or next(
                (t for t in types if self._subs.get((topic, t), 0) is not None), None
            )
            writers = [i for i in infos if i.topic_type == type_name]
            if type_name is None or not writers:  # only readers so far: wait for a publisher
                continue
            if self._subscribe(topic, type_name, writers):
                self._active[topic] = type_name
                new.append(topic)
            self._skip_others(topic, types, type_name)
        return new

    def _skip_others(self, topic: str, types: list[str], active: str | None) -> None:
        for type_name in types:
            if active is not None and type_name != active and (topic, type_name) not in self._subs:
                self._skip(topic, type_name, f"another type ({active}) is recorded here")

    def _note_publishers(self, topic: str, infos: list) -> None:
        for info in infos:
            if info.node_name in self.own_nodes:
                self.own_types.setdefault(topic, info.topic_type)
            else:
                name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                known = self.foreign_publishers.setdefault(topic, [])
                if name not in known:
                    known.append(name)

    def _skip(self, topic: str, type_name: str, why: str) -> bool:
        self.node.get_logger().warning(f"recorder: not recording {topic} [{type_name}]: {why}")
        self.skipped_types.setdefault(topic, []).append(type_name)
        self._subs[(topic, type_name)] = None
        return False

    def _subscribe(self, topic: str, type_name: str, infos: list) -> bool:
        try:
            msg_cls = message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            return self._skip(topic, type_name, f"no Python type ({exc})")
        latched = any(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        try:
            conn = self.writer.add_connection(
                topic,
                type_name,
                typestore=self.typestore,
                offered_qos_profiles=[_bag_qos(reliable, latched, 10 if latched else 1000)],
            )
        except Exception as exc:  # rosbags TypesysError: not in the bag's type store
            return self._skip(topic, type_name, f"unknown to the bag type store ({exc})")
        self.counts.setdefault(topic, 0)
        callback = self._callback(topic, conn, type_name in SAMPLE_STAMPED_TYPES)
        try:
            self._subs[(topic, type_name)] = self.node.create_subscription(
                msg_cls, topic, callback, qos, raw=True
            )
        except Exception as exc:  # noqa: BLE001 - the middleware refused this (topic, type)
            return self._skip(topic, type_name, f"cannot subscribe ({exc})")
        return True

    def unmatched(self) -> list[str]:
        """Subscribed topics whose reader has not matched a writer yet (samples may be lost)."""
        subs = [(t, s) for (t, _), s in self._subs.items() if s is not None]
        return [t for t, s in subs if s.get_publisher_count() < 1]

    def _callback(self, topic: str, conn: object, stamped: bool) -> Callable[[bytes], None]:
        write, counts = self.writer.write, self.counts

        def guarded(record: Callable[[bytes], None]) -> Callable[[bytes], None]:
            def callback(data: bytes) -> None:
                try:
                    record(data)
                except Exception as exc:  # noqa: BLE001 - one bad message never ends a run
                    self.callback_errors[topic] = self.callback_errors.get(topic, 0) + 1
                    if self.callback_errors[topic] == 1:
                        self.node.get_logger().error(f"recorder: {topic}: {exc!r}")

            return callback

        def bad_stamp() -> int:
            self.bad_stamps[topic] = self.bad_stamps.get(topic, 0) + 1
            return self.clock_ns

        if topic == "/clock":

            def on_clock(data: bytes) -> None:
                t_ns = stamp_ns(data)
                if t_ns is None:  # not a time: record it, but do not move the clock
                    write(conn, bad_stamp(), data)
                    counts[topic] += 1
                    return
                self.clock_ns = t_ns
                write(conn, t_ns, data)
                counts[topic] += 1
                self.last_write_ns = t_ns
                if self._on_clock is not None:
                    self._on_clock(t_ns)

            return guarded(on_clock)

        if stamped:

            def on_sample(data: bytes) -> None:
                t_ns = stamp_ns(data)
                write(conn, bad_stamp() if t_ns is None else t_ns, data)
                counts[topic] += 1

            return guarded(on_sample)

        def on_message(data: bytes) -> None:
            write(conn, self.clock_ns, data)
            counts[topic] += 1

        return guarded(on_message)

    def flush(self) -> None:
        """Write the pending MCAP chunk to disk (what a killed run can still recover)."""
        storage = getattr(self.writer, "storage", None)
        if self._closed or storage is None or not hasattr(storage, "close_chunk"):
            return
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def report(self) -> dict[str, object]:
        """What the recorder did not record as-is (for summary.json)."""
        return {
            "bad_stamps": dict(sorted(self.bad_stamps.items())),
            "skipped_types": dict(sorted(self.skipped_types.items())),
            "callback_errors": dict(sorted(self.callback_errors.items())),
            "foreign_publishers": dict(sorted(self.foreign_publishers.items())),
            "own_types": dict(sorted(self.own_types.items())),
        }

    @property
    def topics(self) -> list[str]:
        return sorted({t for (t, _), s in self._subs.items() if s is not None})

    def total(self) -> int:
        return sum(self.counts.values())

    def own_total(self) -> int:
        """Messages on project topics nobody else publishes on (foreign traffic never stops)."""
        own = [t for t in self.own_types if t not in self.foreign_publishers]
        return sum(self.counts.get(t, 0) for t in own)

    def close(self) -> None:
        """Destroy the subscriptions and finalize the bag (metadata.yaml, MCAP footer)."""
        if self._closed:
            return
        self._closed = True
        try:
            for sub in self._subs.values():
                if sub is not None:
                    self.node.destroy_subscription(sub)
        finally:
            self.writer.close()
