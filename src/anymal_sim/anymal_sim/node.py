"""anymal_sim node: steps the MuJoCo world (BatchWorld, N = 1) and publishes its sensors.

Lockstep (default): after publishing the state of physics step k (stamp t_k) the node waits for
/joint_torques stamped t_k, applies them for one 5 ms step and publishes step k+1 - the training
loop, one message hop per substep. A late (lockstep_timeout_s of wall time) or invalid torque
message puts the step in the safe state instead (`safe_torque`: hold the default pose with the
training PD gains, or zero torque), counted and logged once per episode of trouble.
Real-time mode steps on a wall timer at 200 Hz x real_time_factor with the latest torques.
Friction changes (/friction, stamped with their effective time) and falls (base contact -> reset)
are handled on policy boundaries only, exactly where the training env handles them.
"""

from __future__ import annotations

import secrets
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, Header, String
from std_srvs.srv import Trigger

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
    InputError,
    JointNameMap,
    TroubleTracker,
    reset_frame_id,
)
from anymal_ros.match_gate import MatchGate
from anymal_ros.params import StartupError, declare_params
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.raw_messages import CountedPublisher, published_counts
from anymal_ros.spin import spin_node
from anymal_ros.stamps import set_stamp, steady_clock
from anymal_sim import constants, lockstep
from anymal_sim.sim_core import SimCore, parse_friction, parse_torques, step_timing_stats
from anymal_sim.sim_params import LIVE_PARAMS, SIM_PARAMS
from anymal_sim.state_messages import StateMessages, friction_layout


class AnymalSimNode(Node):
    """The simulated ANYmal C; see the module docstring for the stepping protocol."""

    def __init__(self) -> None:
        super().__init__("anymal_sim")
        p = declare_params(self, SIM_PARAMS, live=LIVE_PARAMS)
        if p.mode not in ("lockstep", "realtime"):
            raise StartupError(f"mode must be lockstep or realtime, got {p.mode!r}")
        if not p.real_time_factor > 0 or p.clock_every_n_steps < 1:
            raise StartupError("real_time_factor must be > 0 and clock_every_n_steps >= 1")
        self.p = p
        self.stats_file = p.stats_file
        self.executor_kind = p.executor
        self.lockstep = p.mode == "lockstep"
        try:
            self.core = SimCore(p.terrain_file, p.seed, p.reset_randomization, p.initial_friction)
        except (OSError, ValueError) as exc:
            raise StartupError(f"terrain_file {p.terrain_file!r}: {exc}") from exc
        self.world = self.core.world
        self.end_step = round(p.duration_s / constants.PHYSICS_DT_S) if p.duration_s > 0 else -1
        self.started = False
        self.done = False
        self._reset_reason: str | None = None
        self._names = JointNameMap(constants.JOINT_NAMES)
        self._latest_tau: np.ndarray | None = None  # realtime mode
        self._latest_tau_ns = -1
        self.counters = {"steps": 0, "safe_steps": 0, "timeouts": 0, "falls": 0, "resets": 0}
        self.counters.update({"late_torques": 0, "friction_changes": 0, "diverged": 0})
        self.counters.update({"late_friction": 0, "friction_received": 0})
        self.session = secrets.token_hex(8)  # resets carry it (input_validation.ResetGate)
        log = self.get_logger()
        self.log = LogThrottle(log, p.log_throttle_s)
        safe = "hold default pose (PD)" if p.safe_torque == "hold" else "zero torque"
        self.trouble = TroubleTracker(
            "torques", *self.log.bind("torques"), safe,
            clear_after=1 if self.lockstep else 50,
        )  # fmt: skip
        self.friction_trouble = TroubleTracker(
            "friction", *self.log.bind("friction"), "keep current"
        )

        hot, latched = reliable_qos(p.qos_depth), latched_qos(p.latched_depth)
        self.pub_clock = CountedPublisher(self, Clock, p.clock_topic, hot)
        self.pub_joints = CountedPublisher(self, JointState, p.joint_states_topic, hot)
        self.pub_imu = CountedPublisher(self, Imu, p.imu_topic, hot)
        self.pub_odom = CountedPublisher(self, Odometry, p.odom_topic, hot)
        self.pub_contacts = CountedPublisher(self, Float64MultiArray, p.contacts_topic, hot)
        self.pub_friction = CountedPublisher(
            self, Float64MultiArray, p.applied_friction_topic, latched
        )
        self.pub_reset = CountedPublisher(self, Header, p.reset_event_topic, latched)
        self.pub_session = CountedPublisher(self, String, p.session_topic, latched_qos(1))
        self.pub_session.publish(String(data=self.session))
        self._counted = [v for v in vars(self).values() if isinstance(v, CountedPublisher)]
        self.messages = StateMessages()
        self.msg_friction = Float64MultiArray()
        self.msg_friction.layout.dim = friction_layout()
        self._known_names = (name_key(constants.JOINT_NAMES), self._names.known)
        self._torque_sub = self.create_subscription(
            JointState, p.torques_topic, self._on_torques, reliable_qos(100), raw=True
        )
        self.create_subscription(
            Float64MultiArray, p.friction_topic, self._on_friction, latched_qos(p.friction_depth)
        )
        self.create_service(Trigger, "~/reset", self._on_reset_service)
        self.create_service(Trigger, "~/start", self._on_start_service)

        steady = steady_clock()
        self._watchdog = self.create_timer(1.0, self._on_watchdog, clock=steady, autostart=False)
        self._rt_timer = None
        self._start_requested = False
        self._start_gate: MatchGate | None = None
        self._publish_friction()
        self.wall_start = 0.0
        self.wall_end = 0.0
        # Per-step wall times (ring buffers): waiting for the torques, and our own step work.
        self._wait_ms = LatencyRing(1 << 15)  # slot k: step k (ticks: k % DECIMATION == 0)
        self._work_ms = LatencyRing(1 << 15)
        self._published_at = 0.0
        self.diagnostics = Diagnostics(self, self._diagnostics)
        log.info(f"ready: {p.mode}, duration {p.duration_s:g} s, safe torque {p.safe_torque}")
        if p.autostart:
            self._open_start_gate()

    @property
    def step(self) -> int:
        """The current physics step k (its state is the one published, stamped t_k)."""
        return self.core.step

    # ------------------------------------------------------------------ messages
    def _publish_state(self) -> None:
        """Publish /clock (every n steps), joint states, IMU, odometry and contacts of step k."""
        with_clock = self.step % self.p.clock_every_n_steps == 0
        clock, joints, imu, odom, contacts = self.messages.fill(
            self.world, lockstep.step_stamp_ns(self.step), with_clock
        )
        if clock is not None:
            self.pub_clock.publish(clock)
        self.pub_joints.publish(joints)
        self.pub_imu.publish(imu)
        self.pub_odom.publish(odom)
        self.pub_contacts.publish(contacts)

    def _publish_friction(self) -> None:
        self.msg_friction.data = [*self.core.friction, lockstep.step_stamp_ns(self.step) * 1e-9]
        self.pub_friction.publish(self.msg_friction)

    # ------------------------------------------------------------------ start-up
    def _open_start_gate(self) -> None:
        """Start once our own endpoints are matched (not just visible) plus `settle_s`: a sample
        written before its writer matched a reader is never delivered (docs/ROS.md, Start-up).
        """
        p = self.p
        links = [
            ("torque writers", self._torque_sub.get_publisher_count, 1),
            ("state readers", self.pub_joints.publisher.get_subscription_count,
             p.min_state_subscribers),
            ("odometry readers", self.pub_odom.publisher.get_subscription_count,
             p.min_odom_subscribers),
        ] + [
            (f"{pub.topic} readers", pub.publisher.get_subscription_count,
             p.min_other_subscribers)
            for pub in (self.pub_clock, self.pub_imu, self.pub_contacts)
        ]  # fmt: skip
        self._start_gate = MatchGate(
            self, links, self._start, period_s=0.05, settle_s=p.settle_s,
            timeout_s=p.start_timeout_s, action="starting",
        )  # fmt: skip

    def _on_start_service(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        """Start as soon as the peers are matched (or start_timeout_s has passed)."""
        res.success = not (self.started or self._start_requested)
        res.message = "starting" if res.success else "already running"
        if res.success:
            self._start_requested = True
            if self._start_gate is None:
                self._open_start_gate()
        return res

    def _start(self) -> None:
        self.started = True
        self.wall_start = time.perf_counter()
        self.get_logger().info(f"stepping ({self.p.mode})")
        self._publish_state()
        self._published_at = time.perf_counter()
        if self.lockstep:
            self._arm_watchdog(self.p.first_step_timeout_s)
        else:
            period = constants.PHYSICS_DT_S / self.p.real_time_factor
            self._rt_timer = self.create_timer(period, self._on_rt_tick, clock=steady_clock())

    # ------------------------------------------------------------------ inputs
    def _on_torques(self, data: bytes) -> None:
        if not self.started or self.done:
            return
        try:
            view = JointStateView(data, self._known_names)
        except InputError as exc:  # unreadable: the step's timeout decides
            self.trouble.report(str(exc), exc.kind)
            return
        t_ns = view.stamp_ns
        if self.lockstep and t_ns != lockstep.step_stamp_ns(self.step):
            self.counters["late_torques"] += 1  # an answer to an older step, or bogus
            return
        try:
            tau = parse_torques(view, self._names, self.p.absurd_torque_nm)
        except InputError as exc:
            self.trouble.report(str(exc), exc.kind)
            if self.lockstep:  # the answer for this step is garbage: safe step now
                self._advance(None)
            return
        if self.lockstep:
            self._advance(tau)
        elif t_ns > self._latest_tau_ns:
            self._latest_tau, self._latest_tau_ns = tau, t_ns

    def _on_friction(self, msg: Float64MultiArray) -> None:
        try:
            value, eff_s = parse_friction(msg.data)
        except InputError as exc:
            self.friction_trouble.report(str(exc), exc.kind)
            return
        self.friction_trouble.clear()
        self.counters["friction_received"] += 1
        effective_ns = lockstep.snap_up_to_policy_grid_ns(lockstep.seconds_to_ns(eff_s))
        if self.started and 0 < effective_ns < lockstep.step_stamp_ns(self.step):
            # Not an input error (the value is applied now), but the run no longer follows
            # the schedule to the step: a lockstep run is not reproducible from here.
            self.counters["late_friction"] += 1
            self.log.warning(
                "late_friction",
                f"friction for t={eff_s:.3f} s arrived at "
                f"t={self.step * constants.PHYSICS_DT_S:.3f} s; "
                "applying it at the next policy boundary (raise the sender's lead_s)",
            )
        if not self.core.friction_queue.push(effective_ns, value):
            self.friction_trouble.report("more pending friction changes than fit", "overflow")
        if not self.started:  # before step 0: everything due at t = 0 applies now
            self._apply_friction()

    def _on_reset_service(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self._reset_reason = "service"
        res.success = True
        res.message = "reset at the next policy boundary"
        return res

    # ------------------------------------------------------------------ stepping
    def _arm_watchdog(self, timeout_s: float) -> None:
        self._watchdog_timeout_s = timeout_s  # for its log line (set before it can fire)
        period_ns = int(timeout_s * 1e9)
        if self._watchdog.timer_period_ns != period_ns:
            self._watchdog.timer_period_ns = period_ns
        self._watchdog.reset()

    def _on_watchdog(self) -> None:
        self._watchdog.cancel()
        if self.lockstep and self.started and not self.done:
            self.counters["timeouts"] += 1
            self.trouble.report(
                f"no torques for t={self.step * constants.PHYSICS_DT_S:.3f} s within "
                f"{self._watchdog_timeout_s:g} s",
                "timeout",
            )
            self._advance(None)

    def _on_rt_tick(self) -> None:
        """Real-time mode: step until sim time catches up with wall time x real_time_factor."""
        elapsed = time.perf_counter() - self.wall_start
        due = int(elapsed * self.p.real_time_factor / constants.PHYSICS_DT_S)
        for _ in range(min(due - self.step, 4)):  # at most 4 catch-up steps per timer tick
            if self.done:
                return
            age_ns = lockstep.step_stamp_ns(self.step) - self._latest_tau_ns
            if self._latest_tau is None or age_ns > lockstep.seconds_to_ns(
                self.p.max_torque_age_s
            ):
                self.trouble.report("torques missing or stale", "stale")
                self._advance(None, report=False)
            else:
                self._advance(self._latest_tau)

    def _advance(self, tau: np.ndarray | None, report: bool = True) -> None:
        """Apply `tau` (None: the safe torque) for one physics step and publish the new state."""
        t0 = time.perf_counter()
        self._wait_ms.record((t0 - self._published_at) * 1e3)
        self._watchdog.cancel()
        if tau is None:
            tau = self.core.safe_torques(self.p.safe_torque)
            self.counters["safe_steps"] += 1
        elif report:
            self.trouble.clear()
        if lockstep.is_policy_step(self.step):
            self._apply_friction()
        self.core.physics_step(tau)
        self.counters["steps"] += 1
        if lockstep.is_policy_step(self.step):
            self._check_reset()
        if self.step == self.end_step:
            self._finish()
        self._publish_state()
        self._published_at = time.perf_counter()
        self._work_ms.record((self._published_at - t0) * 1e3)
        if self.lockstep and not self.done:
            self._arm_watchdog(self.p.lockstep_timeout_s)

    def _apply_friction(self) -> None:
        if self.core.apply_due_friction():
            self.counters["friction_changes"] += 1
            self._publish_friction()

    def _check_reset(self) -> None:
        reason = self.core.reset_if_needed(self._reset_reason, self.p.auto_reset_on_fall)
        if reason is None:
            return
        if reason in ("diverged", "fall"):
            self.counters["diverged" if reason == "diverged" else "falls"] += 1
        self._reset_reason = None
        self.counters["resets"] += 1
        event = Header(frame_id=reset_frame_id(reason, self.session))
        set_stamp(event.stamp, lockstep.step_stamp_ns(self.step))
        self.pub_reset.publish(event)
        self.log.info("reset", f"reset ({reason}) at t={self.step * constants.PHYSICS_DT_S:.2f} s")

    def _finish(self) -> None:
        self.done = True
        self.wall_end = time.perf_counter()
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        wall = self.wall_end - self.wall_start
        sim = self.step * constants.PHYSICS_DT_S
        self.get_logger().info(
            f"done: {sim:.2f} s sim in {wall:.2f} s wall (RTF {sim / max(wall, 1e-9):.2f}), "
            f"{self.counters['timeouts']} timeouts, {self.counters['falls']} falls"
        )

    # ------------------------------------------------------------------ stats
    def stats(self) -> dict[str, object]:
        end = self.wall_end or time.perf_counter()
        return {
            "node": self.get_name(),
            "published": published_counts(*self._counted),
            "sim_s": self.step * constants.PHYSICS_DT_S,
            "wall_s": end - self.wall_start if self.started else 0.0,
            "done": self.done,
            "counters": dict(self.counters),
            "torque_input": self.trouble.stats(),
            "step_wall_ms": self._timing_stats(),
            "friction_input": self.friction_trouble.stats(),
            **self._friction_counts(),
            "log_lines_held_back": self.log.held_back,
        }

    def _friction_counts(self) -> dict[str, int]:
        """Scheduled friction changes that came into force, were superseded or refused."""
        q = self.core.friction_queue
        return {
            "friction_changes_received": self.counters["friction_received"],
            "friction_changes_applied": q.applied,
            "friction_changes_superseded": q.superseded,
            "friction_changes_refused": q.refused,
            "friction_changes_pending": q.pending,
        }

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        """/diagnostics: counters, input trouble, safe state, step timing (anymal_ros.health)."""
        safe = self.trouble.active or self.friction_trouble.active
        level = DIAG_WARN if safe else DIAG_OK
        state = "stepping" if self.started and not self.done else ("done" if self.done else "")
        message = ("safe torque: " if self.trouble.active else "") + (state or "waiting")
        values: dict[str, object] = {"sim_s": self.step * constants.PHYSICS_DT_S, **self.counters}
        values.update(self._friction_counts())
        values["step_work_ms_p99"] = self._work_ms.recent_percentile(99)
        values.update(trouble_values("torque_input", self.trouble))
        values.update(trouble_values("friction_input", self.friction_trouble))
        return level, message, values

    def _timing_stats(self) -> dict[str, float]:
        """p50/p99 of the lockstep wait (state published -> torques back) and of our work."""
        return step_timing_stats(self._wait_ms.values(), self._work_ms.values())


def main(args: list[str] | None = None) -> None:
    """Run the simulator node until Ctrl-C; exit code 2 if it cannot start."""
    raise SystemExit(spin_node(AnymalSimNode, args))


if __name__ == "__main__":
    main()
