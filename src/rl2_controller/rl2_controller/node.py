"""rl2_controller node: the exported RL² policy at 50 Hz of sim time.

On every policy tick (the first joint state of each 20 ms period, i.e. k % 4 == 0 in lockstep)
it waits for the odometry with the same stamp, builds the observation the export was trained
on (48-D, or 45-D for "no_lin_vel"; `observation.build_observation`), runs the policy (GRU
state carried across ticks and episodes, RL²) and publishes joint targets = default + 0.5 *
action stamped with the tick, so the actuator node can match them to the state. The velocity
command comes from /cmd_vel as TwistStamped "valid from its stamp" (deterministic schedules) or
plain Twist (latest wins).

Safe state: on an invalid or stale input, a missing odometry (input_timeout_s of wall time) or
a non-finite policy output, the tick publishes the DEFAULT POSE as targets (action 0; the
actuator's PD holds it with damping) and the last action is zeroed. The policy resumes on the
next valid tick. A missing, corrupt or incompatible policy stops the node at start-up (exit 2).

Start-up: the state and odometry are subscribed only once min_target_subscribers readers of
the targets (and min_output_subscribers readers of each optional output below) are matched, so
the sim (which waits for its state readers) cannot send step 0 before the first targets can
reach the actuator and the recorder.

A policy with a ground estimator (v2 exports) also publishes its estimate on
~/ground_estimate every tick: a sensor_msgs/JointState used as a stamped named vector (names
"mu", "base_lin_vel_x", ... in `position`), so a bag holds the robot's belief beside the true μ.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String

from anymal_ros.cdr import JointStateView, name_key, odometry_fields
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
from anymal_ros.params import StartupError, declare_params
from anymal_ros.qos import latched_qos, reliable_qos
from anymal_ros.raw_messages import CountedPublisher, RawTemplate, published_counts
from anymal_ros.spin import spin_node
from anymal_ros.stamps import cdr_stamp_ns, stamp_ns, steady_clock
from anymal_sim import constants, lockstep
from rl2_controller.command_input import CommandInput
from rl2_controller.deployment import (
    DeploymentError,
    default_policy_path,
    load_policy,
    projected_gravity,
)
from rl2_controller.node_params import CONTROLLER_PARAMS, LIVE_PARAMS, NODE_NAME
from rl2_controller.observation import build_observation, proprio_dim
from rl2_controller.policy_outputs import PolicyOutputs

# The odometry deadline is checked this many times per input_timeout_s (a timeout fires after
# 1 to 1 + 1/WATCHDOG_CHECKS timeouts).
WATCHDOG_CHECKS = 4


def raw_stamp_ns(data: bytes) -> int:
    """Header stamp of a serialized message whose first field is std_msgs/Header."""
    if len(data) < 12:
        raise InputError(f"{len(data)}-byte message is too short", "malformed")
    return cdr_stamp_ns(data)


class Rl2ControllerNode(Node):
    """Observation -> policy -> joint targets at every policy tick of sim time."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        p = declare_params(self, CONTROLLER_PARAMS, live=LIVE_PARAMS)
        self.p = p
        self.stats_file = p.stats_file
        self.executor_kind = p.executor
        torch.set_num_threads(max(1, p.torch_threads))
        try:
            self.policy = load_policy(p.policy_path, p.policy_backend, p.observation)
        except DeploymentError as exc:
            raise StartupError(str(exc)) from exc
        self.observation = self.policy.metadata["observation"]
        self.carry_hidden = bool(self.policy.metadata.get("rl2_carry_hidden", True))
        self._warm_up()
        self._last_action = np.zeros(constants.NUM_JOINTS)
        self._last_tick = -1
        self._state: tuple[int, np.ndarray, np.ndarray] | None = None
        self._odom: tuple[int, bytes] | None = None  # latest odometry (stamp, raw CDR)
        self._names = JointNameMap(constants.JOINT_NAMES)
        self._known_names = (name_key(constants.JOINT_NAMES), self._names.known)
        self._state_stamps = StampGuard(max_forward_ns=lockstep.seconds_to_ns(1.0))
        self._odom_stamps = StampGuard(max_forward_ns=lockstep.seconds_to_ns(1.0))
        self._tick_ms = LatencyRing(columns=2)  # wall, thread CPU (ms) per tick
        self._tick_t0 = (0.0, 0.0)
        self._state_parse = (0.0, 0.0)
        self.counters = {"ticks": 0, "safe_ticks": 0, "timeouts": 0, "resets": 0}
        self.counters.update({"late_cmd_vel": 0, "cmd_vel_received": 0, "rejected_resets": 0})
        self.counters["cmd_vel_far_future"] = 0
        self.reset_gate = ResetGate()
        log = self.get_logger()
        self.log = LogThrottle(log, p.log_throttle_s)
        self.trouble = TroubleTracker(
            "controller inputs", *self.log.bind("inputs"), "default pose"
        )
        self.cmd_trouble = TroubleTracker("cmd_vel", *self.log.bind("cmd_vel"), "zero command")

        hot = reliable_qos(p.qos_depth)
        self.pub_targets = CountedPublisher(self, JointState, p.joint_targets_topic, hot)
        self.outputs = PolicyOutputs(
            self, self.policy, hot, p.hidden_topic if p.publish_hidden else None,
            p.ground_estimate_topic,
        )  # fmt: skip
        zeros = np.zeros(constants.NUM_JOINTS)  # target velocity 0 and no feed-forward torque
        self.raw_targets = RawTemplate(
            JointState(
                name=list(constants.JOINT_NAMES), position=zeros, velocity=zeros, effort=zeros
            ),
            {"position": "position"},
        )
        self.cmd = CommandInput(self, p, self.counters, self.log, self.cmd_trouble)
        self.create_subscription(Header, p.reset_event_topic, self._on_reset, latched_qos(10))
        self.create_subscription(String, p.session_topic, self._on_session, latched_qos(1))
        # The odometry watchdog is a deadline checked WATCHDOG_CHECKS times per timeout by a
        # periodic timer: re-arming and cancelling an rcl timer on every tick cost ~20 us.
        self._odom_wait: tuple[int, float] | None = None  # (tick stamp, wall deadline)
        self._watchdog = self.create_timer(
            p.input_timeout_s / WATCHDOG_CHECKS, self._on_watchdog, clock=steady_clock()
        )
        # The state is subscribed only once the readers of the targets (and, for a recorder, of
        # each GRU state/estimate output) are matched (MatchGate): the sim, which counts our state
        # readers, then cannot start before the outputs of its first tick can be delivered.
        targets = self.pub_targets
        links = [(f"{targets.topic} readers", targets.publisher.get_subscription_count,
                  p.min_target_subscribers)]  # fmt: skip
        links += [(f"{out.topic} readers", out.publisher.get_subscription_count,
                   p.min_output_subscribers) for out in self.outputs.publishers]  # fmt: skip
        self.input_gate = MatchGate(self, links, self._subscribe_state)
        self.diagnostics = Diagnostics(self, self._diagnostics)
        meta = self.policy.metadata
        log.info(
            f"ready: {meta.get('algo')} trained on {meta.get('train_friction')} with "
            f"{meta.get('actuator')} actuator, observation {self.observation}, estimator "
            f"{list(self.policy.estimator_outputs) or 'none'}, RL² carry {self.carry_hidden}, "
            f"evaluated with {self.policy.backend}"
        )
        if self.policy.backend_note:
            log.warning(f"policy: TorchScript path used because the {self.policy.backend_note}")

    def _subscribe_state(self) -> None:
        p, hot = self.p, reliable_qos(self.p.qos_depth)
        self.create_subscription(JointState, p.joint_states_topic, self._on_state, hot, raw=True)
        self.create_subscription(Odometry, p.odom_topic, self._on_odom, hot, raw=True)

    def _warm_up(self) -> None:
        """A few forward passes so the first real tick is not slowed by torch's lazy init."""
        zeros = np.zeros(proprio_dim(self.observation), dtype=np.float32)
        for _ in range(5):
            a = self.policy.act(zeros)
            if np.asarray(a).shape != (constants.NUM_JOINTS,):
                raise StartupError(f"policy returned an action of shape {np.shape(a)}")
        self.policy.reset()

    # ------------------------------------------------------------------ inputs
    # Joint states and odometry arrive at 200 Hz but only every 4th pair is used: both are
    # subscribed raw, the stamp is read from the CDR bytes, and a message is parsed
    # (anymal_ros.cdr) and validated only when it belongs to a new policy tick.
    def _on_state(self, data: bytes) -> None:
        try:
            t_ns = raw_stamp_ns(data)
            if self._state_stamps.check(t_ns):  # the sim restarted: follow its new clock
                self._last_tick, self._state, self._odom = -1, None, None
                self.cmd.last_tick_ns = None
        except InputError as exc:  # nothing to answer: the stamp itself is wrong
            self.trouble.report(f"joint state: {exc}", exc.kind)
            return
        self.cmd.latest_state_ns = t_ns
        if not self._is_new_tick(t_ns):
            return
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            msg = JointStateView(data, self._known_names)
            perm = self._names.permutation(msg.names)
            n, p = constants.NUM_JOINTS, self.p
            q = check_vector(msg.position, n, p.max_joint_pos_rad, "position")
            qd = check_vector(msg.velocity, n, p.max_joint_vel_rad_s, "velocity")
        except InputError as exc:
            self.trouble.report(f"joint state: {exc}", exc.kind)
            self._publish_safe(t_ns)  # answer the tick anyway, with the safe targets
            return
        self._state = (t_ns, self._names.reorder(q, perm), self._names.reorder(qd, perm))
        self._state_parse = (time.perf_counter() - t0, time.thread_time() - c0)
        self._try_tick()

    def _is_new_tick(self, t_ns: int) -> bool:
        return lockstep.step_index(t_ns) // constants.DECIMATION > self._last_tick

    def _on_odom(self, data: bytes) -> None:
        try:
            t_ns = raw_stamp_ns(data)
            if self._odom_stamps.check(t_ns):
                self._odom = None
        except InputError as exc:
            self.trouble.report(f"odometry: {exc}", exc.kind)
            return
        self._odom = (t_ns, data)
        if self._state is not None:
            self._try_tick()

    def _parse_odom(self, data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _stamp, pose, lin, ang = odometry_fields(data)
        bound = self.p.max_base_vel
        v = check_vector(lin, 3, bound, "v")
        w = check_vector(ang, 3, bound, "w")
        quat = check_vector(pose[[6, 3, 4, 5]], 4, 2.0, "orientation")  # xyzw -> wxyz
        norm = math.sqrt(float(quat @ quat))  # np.linalg.norm costs 3x more here
        if abs(norm - 1.0) > 0.01:
            raise InputError(f"orientation quaternion norm {norm:.3f}", "quaternion")
        if abs(norm - 1.0) > 1e-9:
            quat = quat / norm
        return v, w, quat

    def _on_session(self, msg: String) -> None:
        for frame_id, refused in self.reset_gate.set_session(msg.data):  # events held till now
            self._judged_reset(frame_id, refused)

    def _on_reset(self, msg: Header) -> None:
        """A new episode: zero the last action; keep the GRU state (RL²) unless told not to.

        Only the simulator's events count (input_validation.ResetGate); others are refused and
        counted.
        """
        self._judged_reset(msg.frame_id, self.reset_gate.check(msg.frame_id, stamp_ns(msg.stamp)))

    def _judged_reset(self, frame_id: str, refused: str | None) -> None:
        if refused == HELD:
            return
        if refused is not None:
            self.counters["rejected_resets"] += 1
            self.log.warning("rejected_reset", f"reset event refused: {refused}")
            return
        self._last_action[:] = 0.0
        if not self.carry_hidden:
            self.policy.reset()
        self.counters["resets"] += 1
        reason = reset_reason(frame_id)
        self.log.info("reset", f"episode reset ({reason}); GRU kept: {self.carry_hidden}")

    def on_live_parameters(self, names: list[str]) -> None:
        """A live parameter changed (declare_params wrote it into self.p); apply side effects."""
        if "input_timeout_s" in names:
            period_s = self.p.input_timeout_s / WATCHDOG_CHECKS
            self._watchdog.timer_period_ns = lockstep.seconds_to_ns(period_s)

    def _on_watchdog(self) -> None:
        """The tick's odometry is late: use the latest one if fresh enough, else the safe pose."""
        wait, state = self._odom_wait, self._state
        if state is None or wait is None or wait[0] != state[0] or time.monotonic() < wait[1]:
            return
        self._odom_wait = None
        t_ns = state[0]
        self.counters["timeouts"] += 1
        odom = self._odom
        max_age = lockstep.seconds_to_ns(self.p.max_input_age_s)
        if odom is not None and t_ns - max_age <= odom[0] <= t_ns:
            self.trouble.report(f"odometry for t={t_ns * 1e-9:.3f} s late; using older", "late")
            self._tick_with(odom[1])
            return
        self.trouble.report(f"no odometry for t={t_ns * 1e-9:.3f} s", "timeout")
        self._publish_safe(t_ns)

    # ------------------------------------------------------------------ tick
    def _try_tick(self) -> None:
        t_ns = self._state[0]
        odom = self._odom
        if odom is None or odom[0] < t_ns:
            if self._odom_wait is None or self._odom_wait[0] != t_ns:  # wait for its odometry
                self._odom_wait = (t_ns, time.monotonic() + self.p.input_timeout_s)
            return
        if odom[0] > t_ns:  # the state of this tick was skipped in between: odometry is newer
            self.trouble.report("odometry newer than the joint state", "stamp_mismatch")
            self._publish_safe(t_ns)
            return
        self._tick_with(odom[1])

    def _tick_with(self, odom_data: bytes) -> None:
        """Parse the tick's odometry, run the policy, publish; the tick time is measured here.

        Tick time = parsing both inputs + observation + policy + publishing the targets (wall
        clock, and CPU time of this thread to tell work from preemption).
        """
        self._tick_t0 = (time.perf_counter(), time.thread_time())
        t_ns = self._state[0]
        try:
            v, w, quat = self._parse_odom(odom_data)
        except InputError as exc:
            self.trouble.report(f"odometry: {exc}", exc.kind)
            self._publish_safe(t_ns)
            return
        self._tick(t_ns, *self._state[1:], v, w, quat)

    def _tick(self, t_ns, q, qd, v, w, quat) -> None:
        gravity_b = projected_gravity(quat)
        obs = build_observation(
            v[None], w[None], gravity_b, self.cmd.at(t_ns)[None], q[None], qd[None],
            self._last_action[None], observation=self.observation,
        )[0]  # fmt: skip
        action = np.asarray(self.policy.act(obs), dtype=np.float64)
        if not np.all(np.isfinite(action)):
            self.trouble.report("policy output is not finite", "policy_output")
            self._publish_safe(t_ns)
        else:
            action = np.clip(action, -self.p.action_clip, self.p.action_clip)
            self._publish(t_ns, constants.joint_targets_from_action(action), timed=True)
            self._last_action = action
            self.trouble.clear()
        self.outputs.publish_estimate(t_ns)  # after the targets: off the lockstep path

    def _publish_safe(self, t_ns: int) -> None:
        self._last_action = np.zeros(constants.NUM_JOINTS)
        self.counters["safe_ticks"] += 1
        self._publish(t_ns, constants.DEFAULT_JOINT_POS_RAD)

    def _publish(self, t_ns: int, targets: np.ndarray, timed: bool = False) -> None:
        self._last_tick = lockstep.step_index(t_ns) // constants.DECIMATION
        self.cmd.last_tick_ns = t_ns
        self._state = None
        self.raw_targets.set_stamp(t_ns)
        self.raw_targets.views["position"][:] = targets
        self.pub_targets.publish(self.raw_targets.data())
        if timed:
            wall0, cpu0 = self._tick_t0
            self._tick_ms.record(
                (time.perf_counter() - wall0 + self._state_parse[0]) * 1e3,
                (time.thread_time() - cpu0 + self._state_parse[1]) * 1e3,
            )
            self.counters["ticks"] += 1
        self.outputs.publish_hidden()

    def stats(self) -> dict[str, object]:
        ms, cpu = self._tick_ms.values(0), self._tick_ms.values(1)
        n = ms.size
        pubs = [self.pub_targets, *self.outputs.publishers]
        return {
            "node": self.get_name(),
            "policy": str(self.p.policy_path or default_policy_path()),
            "published": published_counts(*pubs),
            "counters": dict(self.counters),
            "tick_ms_p50": float(np.percentile(ms, 50)) if n else None,
            "tick_ms_p99": float(np.percentile(ms, 99)) if n else None,
            "tick_ms_max": float(np.max(ms)) if n else None,
            "tick_cpu_ms_p50": float(np.percentile(cpu, 50)) if n else None,
            "tick_cpu_ms_p99": float(np.percentile(cpu, 99)) if n else None,
            "inputs": self.trouble.stats(),
            "cmd_vel": self.cmd_trouble.stats(),
            "log_lines_held_back": self.log.held_back,
        }

    def _diagnostics(self) -> tuple[int, str, dict[str, object]]:
        """/diagnostics: counters, input trouble, safe state, tick latency (anymal_ros.health)."""
        safe = self.trouble.active
        level = DIAG_WARN if safe or self.cmd_trouble.active else DIAG_OK
        message = "safe state: default pose" if safe else "running policy"
        if not self.input_gate.is_open:
            message = "waiting for " + ", ".join(self.input_gate.missing())
        cmd = self.cmd.queue.current
        values: dict[str, object] = dict(self.counters)
        values["cmd_vel_in_force"] = "" if cmd is None else " ".join(f"{c:.3f}" for c in cmd)
        values["tick_ms_p50"] = self._tick_ms.recent_percentile(50)
        values["tick_ms_p99"] = self._tick_ms.recent_percentile(99)
        values.update(trouble_values("inputs", self.trouble))
        values.update(trouble_values("cmd_vel", self.cmd_trouble))
        return level, message, values


def main(args: list[str] | None = None) -> None:
    """Run the controller until Ctrl-C; exit code 2 if the policy cannot be used."""
    raise SystemExit(spin_node(Rl2ControllerNode, args))


if __name__ == "__main__":
    main()
