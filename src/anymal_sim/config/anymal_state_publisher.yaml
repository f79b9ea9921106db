# anymal_state_publisher parameters (--ros-args --params-file this.yaml). Defaults in
# state_publisher.py (PARAMS); docs/VISUALIZATION.md describes the topics.
/**/anymal_state_publisher:  # any namespace (-r __ns:=/robot1)
  ros__parameters:
    use_sim_time: true                   # stamps follow the sim's /clock
    joint_states_topic: joint_states
    odom_topic: odom
    robot_description_topic: robot_description
    tf_topic: /tf
    tf_static_topic: /tf_static
    max_rate_hz: 50.0                    # /tf per stream per second of sim time
    qos_depth: 100
