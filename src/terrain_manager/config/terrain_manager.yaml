# terrain_manager node parameters (--ros-args --params-file this.yaml). Declared defaults in node.py.
/**/terrain_manager:  # any namespace (-r __ns:=/robot1)
  ros__parameters:
    use_sim_time: true
    condition: RI                # 0.0 | 0.1 | 0.5 | 1.0 | RR | RI | path/to/schedule.yaml
    seed: 0
    horizon_s: 600.0
    random_range: [0.0, 1.0]
    ri_interval_s: [5.0, 10.0]
    lead_s: 2.0                  # publish each change this long (sim s) before it applies
    check_period_s: 0.02
    friction_topic: friction
    history_depth: 1000          # every change sent ahead must fit (checked at start-up)
    executor: events
