# Actuator-net pipeline (python -m actuator_net.generate_data / train / evaluate).
# Keys are checked against actuator_net.config; an unknown key is an error.
generate:
  seed: 0
  episode_s: 8.0              # one episode per env and excitation family
  train_envs_per_family: 48
  val_envs_per_family: 8
  test_envs_per_family: 8     # the test split also runs the two test-only families
  out_dir: data/actuator      # relative to the current directory; gitignored
  nthread: 2
train:
  seed: 0
  taps: [0, 1, 2, 3, 4, 5]    # position error and velocity at t, t-5 ms, ..., t-25 ms
  hidden: [16, 16]            # chosen by measured accuracy vs cost (docs/ACTUATOR.md)
  activation: tanh            # one kernel per layer (softsign, Hwangbo et al. 2019, needs three)
  linear_skip: false
  epochs: 80
  batch_size: 4096
  lr: 0.003
  samples_per_epoch: 1000000
  threads: 1                  # one thread: no OpenMP spin-waiting on a shared 2-core box
