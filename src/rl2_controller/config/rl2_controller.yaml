# rl2_controller node parameters (--ros-args --params-file this.yaml). Declared defaults in node.py.
/**/rl2_controller:  # any namespace (-r __ns:=/robot1)
  ros__parameters:
    use_sim_time: true
    policy_path: ""              # empty: <repo>/policies/ppo_rnn_concat_rr_v2_balance
    joint_states_topic: joint_states     # relative: -r __ns:=/robot1 moves the robot
    odom_topic: odom
    cmd_vel_topic: cmd_vel            # volatile (teleop) and transient-local writers
    cmd_vel_stamped: true        # TwistStamped valid from its stamp; false: Twist, latest wins
    cmd_vel_max_lead_s: 60.0     # a stamp further ahead of sim time (wall clock?): apply now
    cmd_vel_depth: 1000          # reader depth of both /cmd_vel subscriptions
    cmd_vel_timeout_s: 0.0       # 0 = a command holds until replaced
    cmd_limits: [1.0, 1.0, 1.0]  # the training command range
    absurd_cmd: 10.0
    joint_targets_topic: joint_targets
    min_target_subscribers: 1    # state subscribed once this many target readers match
    min_output_subscribers: 0    # ... and this many readers of ~/hidden_state and ~/ground_estimate (a recorder)
    observation: ""              # empty: the export's variant (with_lin_vel | no_lin_vel); else must match it
    ground_estimate_topic: ~/ground_estimate  # JointState (names mu, base_lin_vel_x/y/z), estimator policies only
    publish_hidden: false
    hidden_topic: ~/hidden_state
    reset_event_topic: anymal_sim/reset_event
    session_topic: anymal_sim/session   # resets are accepted only with this run's token
    input_timeout_s: 0.5
    max_input_age_s: 0.01
    max_joint_pos_rad: 10.0
    max_joint_vel_rad_s: 100.0
    max_base_vel: 20.0
    action_clip: 100.0
    torch_threads: 1
    policy_backend: auto  # numpy once it reproduces the TorchScript; or torchscript
    qos_depth: 1000
    log_throttle_s: 10.0         # repeated warnings: one line per key per this (wall s)
    executor: events
