"""`anymal_analyze BAG`: the slip-test summary recomputed from a recorded bag (ROS-free).

Everything comes from the bag: joint states, odometry, contacts, joint targets, /cmd_vel, the
friction actually applied by the sim (or the terrain manager's schedule), reset events and, for
a policy with a ground estimator, the controller's ~/ground_estimate (μ̂ beside the true μ).
Per policy step (20 ms) it rebuilds what the training env would have scored, with the training
reward kernels (`rl2_controller.rewards.reward_terms`), so "return" is on the thesis's scale.
Per friction segment it reports the mean velocity-tracking error, falls, foot-slip distance,
return, and at each change of μ (`anymal_bringup.adaptation`): the recovery time (until the
tracking error stays below `threshold_m_s` for 1 s; "not recovered" otherwise) and, with an
estimator, the identification time (until |μ̂ − μ| < 0.1 holds for 0.5 s). The time above the
threshold uses the centred `window_s` moving average of the error.

Other participants of the domain may have published into the bag: a message of another type
on a project topic, one that does not decode, does not carry the 12 joints or has a stamp that
is no sim time (negative, off the 5 ms grid, later than the last /clock) is skipped and counted
in `BagData.skipped` (`summary["skipped"]`), never allowed to end the analysis.
`--repair BAG` rebuilds metadata.yaml (and the MCAP footer) of a bag whose writer was killed.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_bringup import adaptation
from anymal_ros.input_validation import reset_reason
from anymal_sim import constants, lockstep
from rl2_controller import rewards as rew

ADAPT_THRESHOLD_M_S = 0.25
ADAPT_WINDOW_S = 0.5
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
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    target_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    cmd: list[tuple[int, np.ndarray]] = field(default_factory=list)
    friction: list[tuple[int, float, float, float]] = field(default_factory=list)
    resets: list[tuple[int, str]] = field(default_factory=list)
    estimate_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    estimate: dict[str, np.ndarray] = field(default_factory=dict)  # name -> values ("mu", ...)


def _deserialize(reader: AnyReader, raw: bytes, msgtype: str) -> object:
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


def _ns(stamp: object) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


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
            rows[wanted[conn.topic]].append(_deserialize(reader, raw, conn.msgtype))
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
            t_ns = _ns(msg.header.stamp)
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
        t_ns = _ns(m.header.stamp)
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
    if [c for c in contacts if c.shape != (12,)]:
        skip(TOPICS["contacts"], sum(1 for c in contacts if c.shape != (12,)))
    contacts = [c for c in contacts if c.shape == (12,)]
    if contacts:  # no stamp: one message per physics step, in order
        data.contacts = np.array(contacts)
    tg = _states(rows["targets"], TOPICS["targets"], end_ns, skip, 1)
    if tg:
        data.target_ns = np.array([r[0] for r in tg], dtype=np.int64)
        data.targets = np.array([r[1] for r in tg])
    for m in rows["cmd_vel"]:
        tw = m.twist if hasattr(m, "twist") else m
        stamp = _ns(m.header.stamp) if hasattr(m, "header") else 0
        data.cmd.append((stamp, np.array([tw.linear.x, tw.linear.y, tw.angular.z])))
    kind = "applied_friction" if rows["applied_friction"] else "friction"
    for m in rows[kind]:
        values = np.asarray(m.data, dtype=np.float64)
        if values.size < 4 or not np.all(np.isfinite(values[:4])) or values[3] < 0:
            skip(TOPICS[kind])
            continue
        s, d, mu, t_s = (float(v) for v in values[:4])
        data.friction.append(
            (lockstep.snap_up_to_policy_grid_ns(lockstep.seconds_to_ns(t_s)), s, d, mu)
        )
    data.friction = sorted(dict((r[0], r) for r in data.friction).values())
    for m in rows["reset_event"]:
        if _on_grid(_ns(m.stamp), end_ns) and _ns(m.stamp) not in {t for t, _ in data.resets}:
            data.resets.append((_ns(m.stamp), reset_reason(m.frame_id)))
        else:  # no sim time, or a second reset of the same step
            skip(TOPICS["reset_event"])
    data.resets.sort()
    _read_estimates(rows["ground_estimate"], end_ns, data, skip)
    return data


def _read_estimates(msgs: list, end_ns: int | None, data: BagData, skip: _Skips) -> None:
    """The controller's ground estimate: one name set (the first message's), on the grid."""
    names, rows = None, []
    for m in msgs:
        t_ns, values = _ns(m.header.stamp), np.asarray(m.position, dtype=np.float64)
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


def _queue_value(entries: list[tuple[int, object]], t_ns: int, default: object) -> object:
    value = default
    for stamp, v in entries:
        if stamp <= t_ns + lockstep.GRID_TOLERANCE_NS:
            value = v
    return value


@dataclass
class StepSeries:
    """Policy-rate series: index i is the step from tick t_i to tick t_i + 20 ms."""

    t_s: np.ndarray
    command: np.ndarray
    lin_vel_b: np.ndarray
    ang_vel_b: np.ndarray
    lin_err: np.ndarray
    reward: np.ndarray
    terms: dict[str, np.ndarray]


def policy_steps(data: BagData, weights: rew.RewardWeights | None = None) -> StepSeries:
    """Re-score the run step by step exactly like `LocomotionEnv.step` (thesis-scale reward)."""
    weights = weights or rew.RewardWeights()
    if data.state_ns.size == 0 or data.odom_ns.size == 0:
        raise ValueError("bag has no joint states or odometry")
    state_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.state_ns)}
    odom_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.odom_ns)}
    target_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.target_ns)}
    contacts_ok = data.contacts.shape[0] == data.state_ns.size
    reset_k = {int(lockstep.step_index(t)) for t, _ in data.resets}
    first = int(lockstep.step_index(int(data.state_ns[0])))
    first += (-first) % constants.DECIMATION
    last = int(lockstep.step_index(int(data.state_ns[-1])))
    feet = rew.FeetAirTime(1)
    dt = constants.POLICY_DT_S
    last_action = np.zeros((1, 12))
    rows: dict[str, list] = defaultdict(list)
    ticks = sorted(k for k in state_k if k >= first and (k - first) % constants.DECIMATION == 0)
    for k in ticks:  # the recorded ticks, never a range: one stray stamp cannot make it huge
        k1 = k + constants.DECIMATION
        if k1 > last or k1 not in state_k or k1 not in odom_k:
            continue
        t_ns = lockstep.step_stamp_ns(k)
        command = np.asarray(_queue_value(data.cmd, t_ns, np.zeros(3)))[None]
        if k in target_k:
            action = (
                data.targets[target_k[k]] - constants.DEFAULT_JOINT_POS_RAD
            ) / constants.ACTION_SCALE
        else:
            action = np.zeros(12)
        action = action[None]
        i0, i1, o1 = state_k[k], state_k[k1], odom_k[k1]
        v, w = data.lin_vel_b[o1][None], data.ang_vel_b[o1][None]
        joint_acc = ((data.qd[i1] - data.qd[i0]) / dt)[None]
        if contacts_ok:
            row = data.contacts[i1]
            in_contact = (row[0:4] > constants.CONTACT_FORCE_THRESHOLD_N)[None]
            thighs = (row[8:12] > 0.5)[None]
        else:
            in_contact = np.zeros((1, 4), dtype=bool)
            thighs = np.zeros((1, 4), dtype=bool)
        first_contact, last_air = feet.update(in_contact, dt)
        terms = rew.reward_terms(
            weights, command, v, w, data.tau[i1][None], joint_acc, action, last_action,
            first_contact, last_air, thighs, dt,
        )  # fmt: skip
        rows["t"].append(t_ns * 1e-9)
        rows["cmd"].append(command[0])
        rows["v"].append(v[0])
        rows["w"].append(w[0])
        rows["err"].append(float(np.linalg.norm(command[0, :2] - v[0, :2])))
        rows["reward"].append(float(sum(x[0] for x in terms.values())))
        for name, x in terms.items():
            rows[f"term/{name}"].append(float(x[0]))
        last_action = action
        if k1 in reset_k:  # a new episode starts at k1: fresh timers and no last action
            feet.reset(np.array([0]))
            last_action = np.zeros((1, 12))
    terms_out = {k[5:]: np.array(v) for k, v in rows.items() if k.startswith("term/")}
    return StepSeries(
        np.array(rows["t"]), np.array(rows["cmd"]).reshape(-1, 3),
        np.array(rows["v"]).reshape(-1, 3), np.array(rows["w"]).reshape(-1, 3),
        np.array(rows["err"]), np.array(rows["reward"]), terms_out,
    )  # fmt: skip


def centred_average(
    t_s: np.ndarray, err: np.ndarray, start_s: float, end_s: float, window_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, means, complete) of the centred `window_s` moving average inside a segment.

    The window is clipped at the segment start (only post-change samples count); `complete`
    marks windows that end inside the segment.
    """
    sel = (t_s >= start_s - 1e-9) & (t_s < end_s - 1e-9)
    ts, es = t_s[sel], err[sel]
    half = window_s / 2
    csum = np.concatenate([[0.0], np.cumsum(es)])
    lo = np.searchsorted(ts, np.maximum(ts - half, start_s) - 1e-9)
    hi = np.searchsorted(ts, ts + half - 1e-9)
    means = (csum[hi] - csum[lo]) / np.maximum(hi - lo, 1)
    return ts, means, ts + half <= end_s + 1e-9


def time_above_s(
    t_s: np.ndarray,
    err: np.ndarray,
    start_s: float,
    end_s: float,
    threshold: float,
    window_s: float,
) -> float:
    """How long the centred moving average is >= threshold inside the segment (s)."""
    _ts, means, complete = centred_average(t_s, err, start_s, end_s, window_s)
    return float(np.count_nonzero(complete & (means >= threshold)) * constants.POLICY_DT_S)


def summarize(
    data: BagData,
    threshold_m_s: float = ADAPT_THRESHOLD_M_S,
    window_s: float = ADAPT_WINDOW_S,
) -> dict[str, object]:
    """The slip-test summary: totals plus one row per friction segment."""
    steps = policy_steps(data)
    end_s = float(data.state_ns[-1]) * 1e-9
    changes = data.friction or [(0, float("nan"), float("nan"), float("nan"))]
    slip_t = data.state_ns * 1e-9
    slip = (
        data.contacts[:, 4:8].sum(axis=1) * constants.PHYSICS_DT_S if data.contacts.size else None
    )
    if slip is not None and slip.size != slip_t.size:
        slip = None
    falls = [t * 1e-9 for t, reason in data.resets if reason in ("fall", "diverged")]
    est_t = data.estimate_ns * 1e-9
    mu_hat = data.estimate.get("mu")
    events = {
        round(e.time_s, 6): e
        for e in adaptation.adaptation_events(
            [(t_ns * 1e-9, mu) for t_ns, _s, _d, mu in changes], steps.t_s, steps.lin_err,
            end_s, threshold_m_s, None if mu_hat is None else (est_t, mu_hat),
        )
    }  # fmt: skip
    segments = []
    for j, (t_ns, static, dynamic, mu) in enumerate(changes):
        start = t_ns * 1e-9
        stop = changes[j + 1][0] * 1e-9 if j + 1 < len(changes) else end_s
        if stop <= start:
            continue
        sel = (steps.t_s >= start - 1e-9) & (steps.t_s < stop - 1e-9)
        seg_return = float(steps.reward[sel].sum())
        duration = stop - start
        event = events.get(round(start, 6))
        est_sel = (est_t >= start - 1e-9) & (est_t < stop - 1e-9)
        segments.append(
            {
                "start_s": round(start, 3),
                "end_s": round(stop, 3),
                "static": static,
                "dynamic": dynamic,
                "mujoco_mu": mu,
                "mean_tracking_error_m_s": float(steps.lin_err[sel].mean()) if sel.any() else None,
                "falls": sum(1 for f in falls if start <= f < stop),
                "foot_slip_m": None
                if slip is None
                else float(slip[(slip_t >= start) & (slip_t < stop)].sum()),
                "return": seg_return,
                "return_per_20s": seg_return * constants.EPISODE_LENGTH_S / duration,
                "friction_change": event is not None,  # a change of μ: recovery is measured
                "recovery_time_s": None if event is None else event.recovery_time_s,
                "identification_time_s": None if event is None else event.identification_time_s,
                "mu_estimate_mean": float(mu_hat[est_sel].mean())
                if mu_hat is not None and est_sel.any()
                else None,
                "time_above_threshold_s": time_above_s(
                    steps.t_s, steps.lin_err, start, stop, threshold_m_s, window_s
                ),
            }
        )
    total_return = float(steps.reward.sum())
    from anymal_bringup.gait import gait_summary

    gait = gait_summary(data, [(s["start_s"], s["end_s"]) for s in segments])
    return {
        "sim_s": end_s,
        "policy_steps": int(steps.t_s.size),
        "return": total_return,
        "return_per_20s": total_return
        * constants.EPISODE_LENGTH_S
        / max(steps.t_s.size * constants.POLICY_DT_S, 1e-9),
        "mean_tracking_error_m_s": float(steps.lin_err.mean()) if steps.lin_err.size else None,
        "falls": len(falls),
        "foot_slip_m": None if slip is None else float(slip.sum()),
        "final_base_pos_w": [float(v) for v in data.pos_w[-1]],
        "adaptation": {
            "threshold_m_s": threshold_m_s,
            "recovery_hold_s": adaptation.RECOVERY_HOLD_S,
            "mu_tolerance": adaptation.MU_TOLERANCE,
            "mu_hold_s": adaptation.MU_HOLD_S,
            "time_above_window_s": window_s,
            "friction_changes": len(events),
            "recovered": sum(e.recovery_time_s is not None for e in events.values()),
            "recovery_median_s": adaptation.median_or_none(
                [e.recovery_time_s for e in events.values()]
            ),
            "identification_median_s": None
            if mu_hat is None
            else adaptation.median_or_none([e.identification_time_s for e in events.values()]),
            "identified": None
            if mu_hat is None
            else sum(e.identification_time_s is not None for e in events.values()),
        },
        "segments": segments,
        "gait": gait,
        "recorded": dict(sorted(data.counts.items())),
        "skipped": dict(sorted(data.skipped.items())),
    }


def format_summary(summary: dict[str, object]) -> str:
    """A fixed-width table, one line per friction segment."""
    estimator = summary["adaptation"].get("identified") is not None
    head = (
        f"{'segment [s]':>15} {'mu_s':>5} {'mu_d':>5} {'mu':>5} {'err m/s':>8} {'falls':>5} "
        f"{'slip m':>7} {'return':>7} {'/20s':>6} {'recov s':>8} {'>thr s':>6}"
        + (f" {'mu_hat':>6} {'ident s':>8}" if estimator else "")
    )
    lines = [head, "-" * len(head)]

    def event_time(s: dict, key: str) -> str:
        value = s[key]
        return "-" if not s["friction_change"] else "never" if value is None else f"{value:.2f}"

    def estimate_columns(s: dict) -> str:
        mu_hat = s["mu_estimate_mean"]
        mu_txt = f"{mu_hat:6.2f}" if mu_hat is not None else f"{'-':>6}"
        return f" {mu_txt} {event_time(s, 'identification_time_s'):>8}"

    for s in summary["segments"]:
        err = s["mean_tracking_error_m_s"]
        slip = s["foot_slip_m"]
        lines.append(
            f"{s['start_s']:6.2f}-{s['end_s']:6.2f}  {s['static']:5.2f} {s['dynamic']:5.2f} "
            f"{s['mujoco_mu']:5.2f} {err if err is not None else float('nan'):8.3f} "
            f"{s['falls']:5d} {slip if slip is not None else float('nan'):7.2f} "
            f"{s['return']:7.2f} {s['return_per_20s']:6.2f} "
            f"{event_time(s, 'recovery_time_s'):>8} {s['time_above_threshold_s']:6.2f}"
            + (estimate_columns(s) if estimator else "")
        )
    lines.append(
        f"total {summary['sim_s']:.1f} s: return {summary['return']:.2f} "
        f"({summary['return_per_20s']:.2f} per 20 s, thesis scale), tracking error "
        f"{summary['mean_tracking_error_m_s']:.3f} m/s, {summary['falls']} falls, "
        f"foot slip {summary['foot_slip_m'] or 0:.2f} m"
    )
    a = summary["adaptation"]
    if a["friction_changes"]:

        def median(v: float | None) -> str:
            return "-" if v is None else f"{v:.2f} s"

        line = (
            f"friction changes {a['friction_changes']}: recovered {a['recovered']} (median "
            f"{median(a['recovery_median_s'])}; error < {a['threshold_m_s']} m/s held "
            f"{a['recovery_hold_s']:g} s)"
        )
        if a["identified"] is not None:
            line += (
                f", identified {a['identified']} (median {median(a['identification_median_s'])}"
                f"; |mu_hat - mu| < {a['mu_tolerance']} held {a['mu_hold_s']:g} s)"
            )
        lines.append(line)
    if summary.get("gait"):
        from anymal_bringup.gait import format_gait

        lines += ["", format_gait(summary["gait"], summary["segments"])]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """CLI: print the summary of BAG (and its JSON with --json)."""
    ap = argparse.ArgumentParser(prog="anymal_analyze", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path, help="rosbag2 directory (MCAP or sqlite3)")
    ap.add_argument("--threshold", type=float, default=ADAPT_THRESHOLD_M_S)
    ap.add_argument("--window", type=float, default=ADAPT_WINDOW_S)
    ap.add_argument("--json", type=Path, help="also write the summary JSON here")
    ap.add_argument("--plot", type=Path, help="also write the PNG plot here")
    ap.add_argument("--video", action="store_true", help="also write <bag dir>/slip_test.mp4")
    ap.add_argument(
        "--repair", action="store_true", help="first finalize a bag whose writer was killed"
    )
    a = ap.parse_args(argv)
    if a.repair:
        from anymal_bringup.bag_repair import repair_bag

        try:
            done = repair_bag(a.bag)
        except (OSError, ValueError) as exc:
            print(f"anymal_analyze: cannot repair {a.bag}: {exc}", file=sys.stderr)
            return 1
        print(f"anymal_analyze: repaired {a.bag}: {done}", file=sys.stderr)
    try:
        data = read_bag(a.bag)
        if a.video:
            from anymal_bringup.video import require_video_topics

            require_video_topics(data)
        summary = summarize(data, a.threshold, a.window)
    except Exception as exc:  # noqa: BLE001 - any unreadable bag: one clear line, exit 1
        hint = "" if (a.bag / "metadata.yaml").is_file() else " (no metadata.yaml: try --repair)"
        print(f"anymal_analyze: {a.bag}: {exc}{hint}", file=sys.stderr)
        return 1
    print(format_summary(summary))
    if summary["skipped"]:
        print(f"skipped (not the run's, or unreadable): {summary['skipped']}")
    if a.json:
        a.json.write_text(json.dumps(summary, indent=1))
    if a.plot:
        from anymal_bringup.plot import plot_run

        plot_run(data, summary, a.plot)
    if a.video:
        from anymal_bringup.video import render_bag_video

        print(f"video: {render_bag_video(a.bag, data=data)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
