# A smoke run of the search on a 2-core machine (not a result: 2 configurations x 2 seeds at
# 65 k samples a trial, ~1 min each): shows that the whole path - Optuna, Repeater, ASHA,
# trials.csv, table and plot - works. `python training/tune.py --config
# training/configs/tune_smoke.yaml`; the real search is training/configs/tune.yaml.
name: smoke
actuator: ideal_pd  # as the committed smoke result was run (before v2 made learned the default)
note: A smoke run of the pipeline at 65 k samples a trial, not a result.
algo: ppo-rnn-concat
train: RR
configurations: 2
seeds: 2
steps: 65536
max_minutes: 10.0
sampler_seed: 0
asha:
  grace_iterations: 8
  reduction_factor: 2
resources_per_trial: {cpu: 2, gpu: 0}
config:
  runner: {num_envs: 32}
  env: {nthread: 1}
search:
  gru_layers: [1, 2]
  gru_hidden_size: {low: 8, high: 128, step: 8}
  seq_len: [32, 64, 128, 256]
  learning_rate: {low: 1.0e-4, high: 3.0e-3, log: true}
