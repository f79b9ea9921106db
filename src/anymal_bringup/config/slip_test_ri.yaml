# The default slip-test scenario (what `anymal_slip_test` runs without --scenario).
# anymal_slip_test --scenario src/anymal_bringup/config/slip_test_ri.yaml [--friction 0.1 ...]
duration_s: 30.0
friction: RI          # 0.0 | 0.1 | 0.5 | 1.0 | RR | RI | path/to/friction_schedule.yaml
seed: 0               # RR/RI draws
cmd_vel:              # [time_s, vx m/s, vy m/s, wz rad/s], piecewise constant
  - [0.0, 0.0, 0.0, 0.0]
  - [1.0, 0.6, 0.0, 0.0]
  - [10.0, 0.4, 0.0, 0.4]
  - [20.0, 0.8, 0.0, 0.0]
