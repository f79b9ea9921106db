"""The controller node's parameters: name -> (typed default, description), and the live ones.

`config/rl2_controller.yaml` holds the same defaults for `--params-file`; parameters not in
`LIVE_PARAMS` are read-only (they shaped the node at start-up).
"""

from __future__ import annotations

from typing import Any

from anymal_ros.params import Validator, non_negative, positive
from rl2_controller.observation import OBSERVATIONS


def cmd_limits_ok(value: list[float]) -> str | None:
    """Validator of cmd_limits: three limits >= 0 (|vx|, |vy|, |wz|)."""
    return None if len(value) == 3 and min(value) >= 0 else "must be 3 values >= 0"


NODE_NAME = "rl2_controller"


CONTROLLER_PARAMS: dict[str, tuple[Any, str]] = {
    "policy_path": ("", "policy dir or policy.pt (empty: the shipped RR policy)"),
    "joint_states_topic": ("joint_states", "sensor_msgs/JointState in"),
    "odom_topic": ("odom", "nav_msgs/Odometry in (base twist in base frame)"),
    "cmd_vel_topic": ("cmd_vel", "velocity command in (volatile or latched)"),
    "cmd_vel_stamped": (True, "TwistStamped, valid from its stamp (else Twist)"),
    "cmd_vel_max_lead_s": (60.0, "a stamp further ahead of sim time: apply now"),
    "cmd_vel_depth": (1000, "reader depth: a schedule sent ahead must fit"),
    "cmd_vel_timeout_s": (0.0, "zero the command if older (sim s); 0 = never"),
    "cmd_limits": ([1.0, 1.0, 1.0], "clip |vx|, |vy|, |wz| to the training range"),
    "absurd_cmd": (10.0, "commands beyond this are invalid (-> zero command)"),
    "joint_targets_topic": ("joint_targets", "sensor_msgs/JointState out"),
    "min_target_subscribers": (1, "state subscribed once this many target readers"),
    "min_output_subscribers": (0, "... and this many readers of each optional output"),
    "observation": ("", f"empty: the export's; else one of {list(OBSERVATIONS)}"),
    "ground_estimate_topic": ("~/ground_estimate", "JointState out (estimator only)"),
    "publish_hidden": (False, "publish the GRU state (analysis)"),
    "hidden_topic": ("~/hidden_state", "std_msgs/Float32MultiArray out"),
    "reset_event_topic": ("anymal_sim/reset_event", "std_msgs/Header in"),
    "session_topic": ("anymal_sim/session", "std_msgs/String in: sim's reset token"),
    "input_timeout_s": (0.5, "wall time to wait for the tick's odometry"),
    "max_input_age_s": (0.01, "after the timeout, older odometry is stale (sim s)"),
    "max_joint_pos_rad": (10.0, "|q| beyond this: invalid"),
    "max_joint_vel_rad_s": (100.0, "|qd| beyond this: invalid"),
    "max_base_vel": (20.0, "|v| (m/s) or |w| (rad/s) beyond this: invalid"),
    "action_clip": (100.0, "clip raw actions like the training env"),
    "torch_threads": (1, "torch intra-op threads (1: lowest latency here)"),
    "policy_backend": ("auto", "auto | numpy | torchscript | onnx (see policy.py)"),
    "qos_depth": (1000, "history depth of the 200 Hz topics"),
    "log_throttle_s": (10.0, "repeated warnings: at most one line per this (wall s)"),
    "stats_file": ("", "write counters as JSON here at exit"),
    "executor": ("events", "events | single"),
}


def resolved_topic(param: str) -> str:
    """A topic parameter's default as an absolute name ("~/x" -> "/rl2_controller/x")."""
    name = CONTROLLER_PARAMS[param][0]
    return f"/{NODE_NAME}/{name[2:]}" if name.startswith("~/") else f"/{name}"


LIVE_PARAMS: dict[str, Validator] = {
    "cmd_vel_timeout_s": non_negative,
    "cmd_vel_max_lead_s": positive,
    "cmd_limits": cmd_limits_ok,
    "absurd_cmd": positive,
    "input_timeout_s": positive,
    "max_input_age_s": non_negative,
    "max_joint_pos_rad": positive,
    "max_joint_vel_rad_s": positive,
    "max_base_vel": positive,
    "action_clip": positive,
}
