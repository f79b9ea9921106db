# anymal_sim node parameters (--ros-args --params-file this.yaml). Declared defaults in node.py.
/**/anymal_sim:  # any namespace (-r __ns:=/robot1)
  ros__parameters:
    use_sim_time: false          # this node IS the clock: it publishes /clock
    mode: lockstep               # lockstep | realtime
    real_time_factor: 1.0        # realtime mode only
    duration_s: 0.0              # 0 = run until stopped
    autostart: true              # false: wait for ~/start (the slip test starts it)
    min_state_subscribers: 1      # step 0 waits until this many /joint_states readers are matched
    min_odom_subscribers: 0
    min_other_subscribers: 0      # ... and /clock, /imu, /contacts readers (a recorder)
    start_timeout_s: 30.0
    settle_s: 0.3
    lockstep_timeout_s: 2.0      # wall s; then the safe torque is applied for that step
    first_step_timeout_s: 10.0
    max_torque_age_s: 0.02       # realtime: torques older than this are stale
    safe_torque: hold            # hold (default pose, Kp 80 / Kd 2) | zero
    absurd_torque_nm: 1000.0
    auto_reset_on_fall: true
    initial_friction: 1.0
    terrain_file: ""             # flat; or a height field .npz (python -m terrain_manager.terrain_file)
    clock_every_n_steps: 4       # /clock at 50 Hz: each /clock costs every use_sim_time node ~0.1 ms
    reset_randomization: false
    seed: 0
    clock_topic: /clock          # global by ROS convention; a per-robot clock: clock
    joint_states_topic: joint_states   # relative: -r __ns:=/robot1 moves the robot
    imu_topic: imu
    odom_topic: odom
    contacts_topic: contacts
    torques_topic: joint_torques
    friction_topic: friction
    applied_friction_topic: ~/applied_friction
    reset_event_topic: ~/reset_event
    session_topic: ~/session     # latched random token; only events carrying it reset
    qos_depth: 1000
    latched_depth: 10
    friction_depth: 1000         # >= the terrain manager's history_depth
    log_throttle_s: 10.0
    executor: events
