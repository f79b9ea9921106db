"""actuator_net node: joint targets + joint states -> joint torques, once per physics step.

It wraps one `Actuator` model with N = 1 (`model`: the learned net by default, the ideal PD, or
the ground-truth SEA model) and calls `torques()` once per received joint state, so a model
with memory keeps its per-joint history across messages exactly as in training.

Lockstep (default): on a policy-tick state (k % 4 == 0) the torques need the targets stamped
with that tick; the node waits for them (target_timeout_s of wall time). Safe states:
  * targets missing, stale (older than max_target_age_s of sim time), invalid, or late after
    the wait: the model holds the DEFAULT POSE (default targets; the PD inside every model
    damps the motion), until valid targets return;
  * joint state invalid (unknown/missing names, NaN, absurd values, stamps going backwards):
    ZERO TORQUE for that message, since no feedback law can be evaluated on it.
Each cause is logged once per episode of trouble. Torques are always finite and within
+-TORQUE_LIMIT_NM.

Start-up: the joint state is subscribed only once min_torque_subscribers torque readers and (in
lockstep) min_target_publishers target writers are matched, so the sim cannot send step 0
before this node can answer it.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String

from actuator_net import factory
from anymal_ros.cdr import JointStateView, name_key
from anymal_ros.health import (
    DIAG_OK,
    DIAG_WARN,
    Diagnostics,
    LatencyRing,
    LogThrottle,
    trouble_values,
)
from anymal_ros.input_validation import (
    HELD,
    InputError,
    JointNameMap,
    ResetGate,
    StampGuard,
    TroubleTracker,
    check_vector,
    reset_reason,
)
from anymal_ros.match_gate import MatchGate
from anymal_ros.params import StartupError, declare_params, non_negative, positive
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.raw_messages import CountedPublisher, RawTemplate, published_counts
from anymal_ros.spin import spin_node
from anymal_ros.stamps import stamp_ns, steady_clock
from anymal_sim import constants, lockstep


class ActuatorNetNode(Node):
    """Per-step torque server for the simulator; see the module docstring for safe states."""

    def __init__(self) -> None:
        super().__init__("actuator_net")
        p = declare_params(
            self,
            {
                "model": ("learned", "learned | ideal_pd | sea"),
                "weights_path": ("", "learned-net .npz (empty: the shipped weights)"),
                "mode": ("lockstep", "lockstep: wait for tick targets | realtime: latest"),
                "target_timeout_s": (1.0, "wall time to wait for the targets of a tick"),
                "max_target_age_s": (0.05, "targets older than this (sim s) are stale"),
                "max_joint_pos_rad": (10.0, "|q| beyond this: invalid state"),
                "max_joint_vel_rad_s": (100.0, "|qd| beyond this: invalid state"),
                "max_target_offset_rad": (3.2, "|target - default| beyond this: invalid"),
                "joint_states_topic": ("joint_states", "sensor_msgs/JointState in"),
                "joint_targets_topic": ("joint_targets", "sensor_msgs/JointState in (position)"),
                "torques_topic": ("joint_torques", "sensor_msgs/JointState out (effort)"),
                "min_torque_subscribers": (1, "state subscribed once this many torque readers"),
                "min_target_publishers": (1, "... and (lockstep) this many target writers"),
                "reset_event_topic": ("anymal_sim/reset_event", "std_msgs/Header in"),
                "session_topic": ("anymal_sim/session", "std_msgs/String in: sim's reset token"),
                "torch_threads": (1, "torch intra-op threads (1: no spinning workers)"),
                "qos_depth": (1000, "history depth of the 200 Hz topics"),
                "log_throttle_s": (10.0, "repeated warnings: at most one line per this (wall s)"),
                "stats_file": ("", "write counters as JSON here at exit"),
                "executor": ("events", "events | single"),
            },
            live={
                "target_timeout_s": positive,
                "max_target_age_s": non_negative,
                "max_joint_pos_rad": positive,
                "max_joint_vel_rad_s": positive,
                "max_target_offset_rad": positive,
            },
        )
        if p.mode not in ("lockstep", "realtime"):
            raise StartupError(f"mode must be lockstep or realtime, got {p.mode!r}")
        self.p = p
        self.stats_file = p.stats_file
        self.executor_kind = p.executor
        self.lockstep = p.mode == "lockstep"
        torch.set_num_threads(max(1, p.torch_threads))
        self.model = factory.make_actuator(
            p.model, 1, weights=p.weights_path or None, error=StartupError
        )
        self._check_model()
        self._state_names = JointNameMap(constants.JOINT_NAMES)
        self._target_names = JointNameMap(constants.JOINT_NAMES)
        self._state_stamps = StampGuard(max_forward_ns=lockstep.seconds_to_ns(1.0))
        self._target_stamps = StampGuard(max_forward_ns=lockstep.seconds_to_ns(1.0))
        self._default = constants.DEFAULT_JOINT_POS_RAD[None].copy()
        self._targets = self._default.copy()
        self._targets_ns: int | None = None
        self._pending: tuple[int, np.ndarray, np.ndarray] | None = None
        self.counters = {"torques": 0, "hold_steps": 0, "zero_steps": 0, "waits": 0}
        self.counters.update({"timeouts": 0, "resets": 0, "rejected_resets": 0})
        self._compute_ms = LatencyRing()
        self.reset_gate = ResetGate()
        log = self.get_logger()
        self.log = LogThrottle(log, p.log_throttle_s)
        self.state_trouble = TroubleTracker("joint states", *self.log.bind("state"), "zero torque")
        self.target_trouble = TroubleTracker(
            "joint targets", *self.log.bind("targets"),
            "hold default pose",
        )  # fmt: skip
        self.pub_torques = CountedPublisher(
            self, JointState, p.torques_topic, reliable_qos(p.qos_depth)
        )
        zeros = np.zeros(constants.NUM_JOINTS)
        self.raw = RawTemplate(
            JointState(
                name=list(constants.JOINT_NAMES), position=zeros, velocity=zeros, effort=zeros
            ),
            {"position": "position", "velocity": "velocity", "effort": "effort"},
        )
        self._known_names = (name_key(constants.JOINT_NAMES), self._state_names.known)
        hot = reliable_qos(p.qos_depth)
        targets_sub = self.create_subscription(
            JointState, p.joint_targets_topic, self._on_targets, hot, raw=True
        )
        self.create_subscription(Header, p.reset_event_topic, self._on_reset, latched_qos(10))
        self.create_subscription(String, p.session_topic, self._on_session, latched_qos(1))
        self._watchdog = self.create_timer(
            p.target_timeout_s, self._on_watchdog, clock=steady_clock(), autostart=False
        )
        # The state is subscribed only once both lockstep links are matched (see MatchGate):
        # the sim, which counts our state reader, then cannot start before the first targets
        # can reach us and our first torques can reach it.
        torques = self.pub_torques
        links = [
            (f"{torques.topic} readers", torques.publisher.get_subscription_count,
             p.min_torque_subscribers),
            (f"{targets_sub.topic_name} writers", targets_sub.get_publisher_count,
             p.min_target_publishers if self.lockstep else 0),
        ]  # fmt: skip
        self.input_gate = MatchGate(self, links, self._subscribe_state)
        self.diagnostics = Diagnostics(self, self._diagnostics)
        log.info(f"ready: model {p.model}, {p.mode}")

    def _subscribe_state(self) -> None:
        p = self.p
        self.create_subscription(
            JointState, p.joint_states_topic, self._on_state, reliable_qos(p.qos_depth), raw=True
        )

    def _check_model(self) -> None:
        """One call on the default pose: a model that cannot produce finite torques fails here."""
        q = constants.DEFAULT_JOINT_POS_RAD[None]
        tau = self.model.torques(q, q, np.zeros_like(q))
        if tau.shape != (1, constants.NUM_JOINTS) or not np.all(np.isfinite(tau)):
            raise StartupError(f"actuator model returned {tau!r} for the default pose")
        self.model.reset(np.array([0]))

    # ------------------------------------------------------------------ inputs
    def _on_state(self, data: bytes) -> None:
        try:
            msg = JointStateView(data, self._known_names)
            t_ns = msg.stamp_ns
            if self._state_stamps.check(t_ns):  # the sim restarted: forget the old timeline
                self._targets_ns, self._pending = None, None
                self._target_stamps = StampGuard(max_forward_ns=lockstep.seconds_to_ns(1.0))
        except InputError as exc:  # a stamp we cannot answer: no output for it
            self.state_trouble.report(str(exc), exc.kind)
            return
        try:
            perm = self._state_names.permutation(msg.names)
            n, p = constants.NUM_JOINTS, self.p
            q = check_vector(msg.position, n, p.max_joint_pos_rad, "position")
            qd = check_vector(msg.velocity, n, p.max_joint_vel_rad_s, "velocity")
        except InputError as exc:
            self.state_trouble.report(str(exc), exc.kind)
            self.counters["zero_steps"] += 1
            self._publish(t_ns, np.zeros((1, constants.NUM_JOINTS)), None, None)
            return
        self.state_trouble.clear()
        q = self._state_names.reorder(q, perm)[None]
        qd = self._state_names.reorder(qd, perm)[None]
        if self._pending is not None:  # a newer state overtook a pending one: serve it first
            self._resolve_pending()
        tick_ns = lockstep.policy_tick_ns(t_ns)
        waiting_for_tick = (
            self.lockstep
            and lockstep.is_policy_step(lockstep.step_index(t_ns))
            and (self._targets_ns is None or self._targets_ns < tick_ns)
        )
        if waiting_for_tick:
            self._pending = (t_ns, q, qd)
            self.counters["waits"] += 1
            self._watchdog.reset()
            return
        self._compute(t_ns, q, qd)

    def _parse_targets(self, data: bytes) -> tuple[int, np.ndarray]:
        msg = JointStateView(data, self._known_names)
        t_ns = msg.stamp_ns
        latest_state = self._state_stamps.last_ns
        if latest_state is not None and t_ns > latest_state + lockstep.POLICY_DT_NS:
            raise InputError(f"targets stamped {t_ns * 1e-9:.3f} s, ahead of the state", "stamp")
        perm = self._target_names.permutation(msg.names)
        x = check_vector(msg.position, constants.NUM_JOINTS, 1e6, "targets")
        x = self._target_names.reorder(x, perm)
        offset = np.abs(x - constants.DEFAULT_JOINT_POS_RAD)
        if np.any(offset > self.p.max_target_offset_rad):
            raise InputError(
                f"target {float(offset.max()):.3g} rad from the default pose "
                f"> {self.p.max_target_offset_rad:g}",
                "magnitude",
            )
        self._target_stamps.check(t_ns)
        return t_ns, x[None]

    def _on_targets(self, data: bytes) -> None:
        try:
            t_ns, targets = self._parse_targets(data)
        except InputError as exc:
            self.target_trouble.report(str(exc), exc.kind)
            self._targets_ns = None  # hold until valid targets return
            if self._pending is not None:
                self._resolve_pending()
            return
        self._targets, self._targets_ns = targets, t_ns
        if self._pending is not None and lockstep.policy_tick_ns(self._pending[0]) <= t_ns:
            self._resolve_pending()

    def _on_session(self, msg: String) -> None:
        for frame_id, refused in self.reset_gate.set_session(msg.data):  # events held till now
            self._judged_reset(frame_id, refused)

    def _on_reset(self, msg: Header) -> None:
        """The sim reset the robot: forget the model's history (only the sim's events count)."""
        self._judged_reset(msg.frame_id, self.reset_gate.check(msg.frame_id, stamp_ns(msg.stamp)))

    def _judged_reset(self, frame_id: str, refused: str | None) -> None:
        if refused == HELD:
            return
        if refused is not None:
            self.counters["rejected_resets"] += 1
            self.log.warning("rejected_reset", f"reset event refused: {refused}")
            return
        self.model.reset(np.array([0]))
        self.counters["resets"] += 1
        self.log.info("reset", f"model state reset ({reset_reason(frame_id)})")

    def on_live_parameters(self, names: list[str]) -> None:
        """A live parameter changed (declare_params wrote it into self.p); apply side effects."""
        if "target_timeout_s" in names:
            self._watchdog.timer_period_ns = lockstep.seconds_to_ns(self.p.target_timeout_s)

    def _on_watchdog(self) -> None:
        if self._pending is None:
            self._watchdog.cancel()
            return
        self.counters["timeouts"] += 1
        self.target_trouble.report(
            f"no targets for t={self._pending[0] * 1e-9:.3f} s "
            f"within {self.p.target_timeout_s:g} s",
            "timeout",
        )
        self._resolve_pending()

    def _resolve_pending(self) -> None:
        self._watchdog.cancel()
        pending, self._pending = self._pending, None
        if pending is not None:
            self._compute(*pending)

    # ------------------------------------------------------------------ output
    def _compute(self, t_ns: int, q: np.ndarray, qd: np.ndarray) -> None:
        t0 = time.perf_counter()
        age_ns = None if self._targets_ns is None else t_ns - self._targets_ns
        if age_ns is not None and 0 <= age_ns <= lockstep.seconds_to_ns(self.p.max_target_age_s):
            targets = self._targets
            self.target_trouble.clear()
        else:
            if age_ns is None:
                self.target_trouble.report("no valid targets", "missing")
            else:
                self.target_trouble.report(f"targets {age_ns * 1e-9:+.3f} s old", "stale")
            targets = self._default
            self.counters["hold_steps"] += 1
        tau = self.model.torques(targets, q, qd)
        tau = np.clip(
            np.nan_to_num(tau, nan=0.0), -constants.TORQUE_LIMIT_NM, constants.TORQUE_LIMIT_NM
        )
        self._publish(t_ns, tau, q, qd)
        self._compute_ms.record((time.perf_counter() - t0) * 1e3)

    def _publish(self, t_ns: int, tau: np.ndarray, q: np.ndarray | None, qd: np.ndarray | None):
        """Torques in effort; position/velocity echo the state they answer (never empty)."""
        raw = self.raw
        raw.set_stamp(max(t_ns, 0))
        raw.views["position"][:] = 0.0 if q is None else q[0]
        raw.views["velocity"][:] = 0.0 if qd is None else qd[0]
        raw.views["effort"][:] = tau[0]
        self.pub_torques.publish(raw.data())
        self.counters["torques"] += 1

    def stats(self) -> dict[str, object]:
        return {
            "node": self.get_name(),
            "model": self.p.model,
            "published": published_counts(self.pub_torques),
            "counters": dict(self.counters),
            **self._compute_ms.summary("compute_ms"),
            "state_input": self.state_trouble.stats(),
            "target_input": self.target_trouble.stats(),
            "log_lines_held_back": self.log.held_back,
        }

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        """/diagnostics: counters, input trouble, safe state, compute time (anymal_ros.health)."""
        safe = self.state_trouble.active or self.target_trouble.active
        message = "answering states"
        if self.target_trouble.active:
            message = "safe state: hold default pose"
        elif self.state_trouble.active:
            message = "safe state: zero torque"
        if not self.input_gate.is_open:
            message = "waiting for " + ", ".join(self.input_gate.missing())
        values: dict[str, object] = dict(self.counters)
        values["compute_ms_p99"] = self._compute_ms.recent_percentile(99)
        values.update(trouble_values("state_input", self.state_trouble))
        values.update(trouble_values("target_input", self.target_trouble))
        return DIAG_WARN if safe else DIAG_OK, message, values


def main(args: list[str] | None = None) -> None:
    """Run the actuator node until Ctrl-C; exit code 2 if the model cannot be loaded."""
    raise SystemExit(spin_node(ActuatorNetNode, args))


if __name__ == "__main__":
    main()
