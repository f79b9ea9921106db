"""Reading a slip-test bag: the project's topics as arrays in sim-time order (ROS-free).

Other participants of the domain may have published into the bag: a message of another type
on a project topic, one that does not decode, does not carry the 12 joints or has a stamp that
is no sim time (negative, off the 5 ms grid, later than the last /clock) is skipped and counted
in `BagData.skipped`, never allowed to end the analysis.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_ros.input_validation import reset_reason
from anymal_ros.stamps import stamp_ns
from anymal_sim import constants, lockstep
from anymal_sim.message_layouts import CONTACTS_SIZE, FRICTION_SIZE

TOPICS = {
    "joint_states": "/joint_states",
    "odom": "/odom",
    "contacts": "/contacts",
    "targets": "/joint_targets",
    "cmd_vel": "/cmd_vel",
    "applied_friction": "/anymal_sim/applied_friction",
    "friction": "/friction",
    "reset_event": "/anymal_sim/reset_event",
    "ground_estimate": "/rl2_controller/ground_estimate",
}
FLOAT_ARRAY = ("std_msgs/msg/Float64MultiArray",)
STATE = ("sensor_msgs/msg/JointState",)
TYPES = {  # the types the project publishes on TOPICS; anything else there is foreign
    "joint_states": STATE,
    "odom": ("nav_msgs/msg/Odometry",),
    "contacts": FLOAT_ARRAY,
    "targets": STATE,
    "cmd_vel": ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Twist"),
    "applied_friction": FLOAT_ARRAY,
    "friction": FLOAT_ARRAY,
    "reset_event": ("std_msgs/msg/Header",),
    "ground_estimate": STATE,
}
# A stamp later than the last /clock by more than this is not from the run.
CLOCK_SLACK_NS = 1_000_000_000


@dataclass
class BagData:
    """Per-topic arrays in sim-time order (stamps in ns)."""

    counts: dict[str, int] = field(default_factory=dict)
    type_counts: dict[str, dict[str, int]] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    state_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    qd: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    odom_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pos_w: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    quat_wxyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # odometry pose
    lin_vel_b: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ang_vel_b: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, CONTACTS_SIZE)))
    target_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    cmd: list[tuple[int, np.ndarray]] = field(default_factory=list)
    friction: list[tuple[int, float, float, float]] = field(default_factory=list)
    resets: list[tuple[int, str]] = field(default_factory=list)
    estimate_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    estimate: dict[str, np.ndarray] = field(default_factory=dict)  # name -> values ("mu", ...)


def deserialize(reader: AnyReader, raw: bytes, msgtype: str) -> object:
    """Deserialize; tolerate the trailing pad bytes some CDR writers add (rosbags is strict)."""
    try:
        return reader.deserialize(raw, msgtype)
    except Exception:
        for cut in (4, 8):
            try:
                return reader.deserialize(raw[:-cut], msgtype)
            except Exception:
                continue
        raise


def _joint_order(names: list[str]) -> np.ndarray:
    index = {n: i for i, n in enumerate(names)}
    return np.array([index[n] for n in constants.JOINT_NAMES])


def _on_grid(t_ns: int, end_ns: int | None) -> bool:
    if t_ns < 0 or (end_ns is not None and t_ns > end_ns):
        return False
    return (
        abs(t_ns - lockstep.step_stamp_ns(int(lockstep.step_index(t_ns))))
        <= lockstep.GRID_TOLERANCE_NS
    )


class _Skips:
    """Counts what read_bag leaves out, per topic."""

    def __init__(self, data: BagData) -> None:
        self.data = data

    def __call__(self, topic: str, n: int = 1) -> None:
        self.data.skipped[topic] = self.data.skipped.get(topic, 0) + n


def _read_messages(reader: AnyReader, data: BagData, skip: _Skips) -> dict[str, list]:
    rows: dict[str, list] = defaultdict(list)
    wanted = {v: k for k, v in TOPICS.items()}
    conns = []
    for conn in reader.connections:
        data.counts[conn.topic] = data.counts.get(conn.topic, 0) + conn.msgcount
        by_type = data.type_counts.setdefault(conn.topic, {})
        by_type[conn.msgtype] = by_type.get(conn.msgtype, 0) + conn.msgcount
        if conn.topic in wanted and conn.msgtype not in TYPES[wanted[conn.topic]]:
            skip(conn.topic, conn.msgcount)
        elif conn.topic in wanted:
            conns.append(conn)
    for conn, _t, raw in reader.messages(connections=conns):
        try:
            rows[wanted[conn.topic]].append(deserialize(reader, raw, conn.msgtype))
        except Exception:  # noqa: BLE001 - a message that does not decode is not the run's
            skip(conn.topic)
    return rows


def _last_clock_ns(reader: AnyReader) -> int | None:
    clocks = [c for c in reader.connections if c.topic == "/clock"]
    if not clocks or not sum(c.msgcount for c in clocks):
        return None
    return max(t for _c, t, _raw in reader.messages(connections=clocks)) + CLOCK_SLACK_NS


def _states(msgs: list, topic: str, end_ns: int | None, skip: _Skips, arrays: int) -> list:
    """(stamp, arrays...) in JOINT_NAMES order, stably sorted; malformed ones skipped."""
    out = []
    for msg in msgs:
        try:
            t_ns = stamp_ns(msg.header.stamp)
            order = _joint_order(list(msg.name))
            values = [np.asarray(a, dtype=np.float64)[order] for a in
                      (msg.position, msg.velocity, msg.effort)[:arrays]]  # fmt: skip
        except (KeyError, IndexError, ValueError, AttributeError):
            skip(topic)
            continue
        if not _on_grid(t_ns, end_ns):
            skip(topic)
            continue
        out.append((t_ns, *values))
    return sorted(out, key=lambda r: r[0])


def read_bag(path: str | Path) -> BagData:
    """Load the topics the summary needs (any bag with these standard types works)."""
    data = BagData()
    skip = _Skips(data)
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        rows = _read_messages(reader, data, skip)
        end_ns = _last_clock_ns(reader)
    states = _states(rows["joint_states"], TOPICS["joint_states"], end_ns, skip, 3)
    if states:
        data.state_ns = np.array([r[0] for r in states], dtype=np.int64)
        data.q, data.qd, data.tau = (np.array([r[i] for r in states]) for i in (1, 2, 3))
    odom = []
    for m in rows["odom"]:
        t_ns = stamp_ns(m.header.stamp)
        if not _on_grid(t_ns, end_ns):
            skip(TOPICS["odom"])
            continue
        odom.append((t_ns, m))
    odom.sort(key=lambda r: r[0])
    if odom:
        data.odom_ns = np.array([t for t, _m in odom], dtype=np.int64)
        pos = [m.pose.pose.position for _t, m in odom]
        data.pos_w = np.array([[p.x, p.y, p.z] for p in pos])
        data.quat_wxyz = np.array([[o.w, o.x, o.y, o.z] for o in
                                   (m.pose.pose.orientation for _t, m in odom)])  # fmt: skip
        tw = [m.twist.twist for _t, m in odom]
        data.lin_vel_b = np.array([[t.linear.x, t.linear.y, t.linear.z] for t in tw])
        data.ang_vel_b = np.array([[t.angular.x, t.angular.y, t.angular.z] for t in tw])
    contacts = [np.asarray(m.data, dtype=np.float64) for m in rows["contacts"]]
    if [c for c in contacts if c.shape != (CONTACTS_SIZE,)]:
        skip(TOPICS["contacts"], sum(1 for c in contacts if c.shape != (CONTACTS_SIZE,)))
    contacts = [c for c in contacts if c.shape == (CONTACTS_SIZE,)]
    if contacts:  # no stamp: one message per physics step, in order
        data.contacts = np.array(contacts)
    tg = _states(rows["targets"], TOPICS["targets"], end_ns, skip, 1)
    if tg:
        data.target_ns = np.array([r[0] for r in tg], dtype=np.int64)
        data.targets = np.array([r[1] for r in tg])
    for m in rows["cmd_vel"]:
        tw = m.twist if hasattr(m, "twist") else m
        stamp = stamp_ns(m.header.stamp) if hasattr(m, "header") else 0
        data.cmd.append((stamp, np.array([tw.linear.x, tw.linear.y, tw.angular.z])))
    kind = "applied_friction" if rows["applied_friction"] else "friction"
    for m in rows[kind]:
        values = np.asarray(m.data, dtype=np.float64)
        head = values[:FRICTION_SIZE]
        if values.size < FRICTION_SIZE or not np.all(np.isfinite(head)) or head[-1] < 0:
            skip(TOPICS[kind])
            continue
        s, d, mu, t_s = (float(v) for v in head)
        data.friction.append(
            (lockstep.snap_up_to_policy_grid_ns(lockstep.seconds_to_ns(t_s)), s, d, mu)
        )
    data.friction = sorted(dict((r[0], r) for r in data.friction).values())
    for m in rows["reset_event"]:
        t_ns = stamp_ns(m.stamp)
        if _on_grid(t_ns, end_ns) and t_ns not in {t for t, _ in data.resets}:
            data.resets.append((t_ns, reset_reason(m.frame_id)))
        else:  # no sim time, or a second reset of the same step
            skip(TOPICS["reset_event"])
    data.resets.sort()
    _read_estimates(rows["ground_estimate"], end_ns, data, skip)
    return data


def _read_estimates(msgs: list, end_ns: int | None, data: BagData, skip: _Skips) -> None:
    """The controller's ground estimate: one name set (the first message's), on the grid."""
    names, rows = None, []
    for m in msgs:
        t_ns, values = stamp_ns(m.header.stamp), np.asarray(m.position, dtype=np.float64)
        names = names or list(m.name)
        if list(m.name) != names or values.size != len(names) or not _on_grid(t_ns, end_ns):
            skip(TOPICS["ground_estimate"])
            continue
        rows.append((t_ns, values))
    if rows:
        rows.sort(key=lambda r: r[0])
        data.estimate_ns = np.array([r[0] for r in rows], dtype=np.int64)
        values = np.array([r[1] for r in rows])
        data.estimate = {name: values[:, i] for i, name in enumerate(names)}


def value_at(entries: list[tuple[int, object]], t_ns: int, default: object) -> object:
    """The latest of the (stamp, value) `entries` in force at `t_ns` (`default` before)."""
    value = default
    for stamp, v in entries:
        if stamp <= t_ns + lockstep.GRID_TOLERANCE_NS:
            value = v
    return value
