# actuator_net node parameters (--ros-args --params-file this.yaml). Declared defaults in node.py.
# (config/actuator_net.yaml is the actuator-net training pipeline's config, not the node's.)
/**/actuator_net:  # any namespace (-r __ns:=/robot1)
  ros__parameters:
    use_sim_time: true
    model: learned               # learned | ideal_pd | sea
    weights_path: ""             # empty: actuator_net/weights/anydrive_mlp.npz
    mode: lockstep               # lockstep: wait for each tick's targets | realtime: latest
    target_timeout_s: 1.0        # wall s (must stay below the sim's lockstep_timeout_s)
    max_target_age_s: 0.05       # sim s; older targets -> hold default pose
    max_joint_pos_rad: 10.0
    max_joint_vel_rad_s: 100.0
    max_target_offset_rad: 3.2
    joint_states_topic: joint_states   # relative: -r __ns:=/robot1 moves the robot
    joint_targets_topic: joint_targets
    torques_topic: joint_torques
    min_torque_subscribers: 1    # state subscribed once this many torque readers match
    min_target_publishers: 1     # ... and (lockstep) this many target writers
    reset_event_topic: anymal_sim/reset_event
    session_topic: anymal_sim/session
    torch_threads: 1
    qos_depth: 1000
    log_throttle_s: 10.0
    executor: events
