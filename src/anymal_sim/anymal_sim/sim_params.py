"""The simulator node's parameters: name -> (typed default, description), and the live ones.

`config/anymal_sim.yaml` holds the same defaults for `--params-file`; parameters not in
`LIVE_PARAMS` are read-only (they shaped the node at start-up).
"""

from __future__ import annotations

from typing import Any

from anymal_ros.params import Validator, non_negative, one_of, positive

SIM_PARAMS: dict[str, tuple[Any, str]] = {
    "mode": ("lockstep", "lockstep | realtime"),
    "real_time_factor": (1.0, "realtime mode: sim seconds per wall second"),
    "duration_s": (0.0, "stop stepping at this sim time (0 = never)"),
    "autostart": (True, "start when peers are up (else wait for ~/start)"),
    "min_state_subscribers": (1, "start waits for this many matched state readers"),
    "min_odom_subscribers": (0, "start waits for this many matched odom readers"),
    "min_other_subscribers": (0, "... and clock, IMU and contact readers (recorder)"),
    "start_timeout_s": (30.0, "autostart anyway after this wall time"),
    "settle_s": (0.3, "wall time between 'peers up' and step 0 (DDS matching)"),
    "lockstep_timeout_s": (2.0, "wall time to wait for the torques of a step"),
    "first_step_timeout_s": (10.0, "the same for step 0 (peers warming up)"),
    "max_torque_age_s": (0.02, "realtime: older torques are stale (sim s)"),
    "safe_torque": ("hold", "late/invalid torques: hold (default-pose PD) | zero"),
    "absurd_torque_nm": (1000.0, "torques beyond this are invalid; up to it: clip"),
    "auto_reset_on_fall": (True, "reset the robot on base contact (a fall)"),
    "initial_friction": (1.0, "ground coefficient until /friction says otherwise"),
    "terrain_file": ("", "ground height field (.npz, terrain_manager); '' = flat"),
    "clock_every_n_steps": (4, "publish /clock every n physics steps (4: 50 Hz)"),
    "seed": (0, "reset randomization seed (reset_randomization only)"),
    "reset_randomization": (False, "randomize resets like training (else default)"),
    "clock_topic": ("/clock", "rosgraph_msgs/Clock out (per robot: 'clock')"),
    "joint_states_topic": ("joint_states", "sensor_msgs/JointState out"),
    "imu_topic": ("imu", "sensor_msgs/Imu out"),
    "odom_topic": ("odom", "nav_msgs/Odometry out (state-estimator stand-in)"),
    "contacts_topic": ("contacts", "std_msgs/Float64MultiArray out (3 x 4)"),
    "torques_topic": ("joint_torques", "sensor_msgs/JointState in (effort)"),
    "friction_topic": ("friction", "std_msgs/Float64MultiArray in (latched)"),
    "applied_friction_topic": ("~/applied_friction", "friction in force (latched)"),
    "reset_event_topic": ("~/reset_event", "std_msgs/Header: stamp, reason;session"),
    "session_topic": ("~/session", "std_msgs/String: this run's reset token"),
    "qos_depth": (1000, "history depth of the 200 Hz topics"),
    "latched_depth": (10, "history depth of latched topics"),
    "friction_depth": (1000, "/friction reader depth (>= the sender's history)"),
    "log_throttle_s": (10.0, "repeated warnings: at most one line per this (wall s)"),
    "stats_file": ("", "write counters as JSON here at exit"),
    "executor": ("events", "events | single"),
}
LIVE_PARAMS: dict[str, Validator] = {
    "lockstep_timeout_s": positive,
    "max_torque_age_s": non_negative,
    "safe_torque": one_of("hold", "zero"),
    "absurd_torque_nm": positive,
    "auto_reset_on_fall": lambda _value: None,
}
