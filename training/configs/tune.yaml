# The GRU hyper-parameter search of thesis §3.6 (Tables 3.3-3.5) on Ray Tune: `python
# training/tune.py`. The thesis grid-searched 1-2 layers, hidden sizes 8-128 and sequence lengths
# 64/128/256 on RR ("random per reset", the RL² setting) with 5 seeds a configuration and ~40 min a
# seed on an RTX 4090; here Optuna (TPE) picks the configurations, ASHA stops the poor ones early
# on the training return, and each configuration trains `seeds` seeds (one trial each).
#
# The reduced budget below is what one session of a 2-core machine affords: 8 configurations x
# 2 seeds x 1.6 M samples (50 iterations of 256 envs x 128 steps, ~7 min a trial when the machine
# is free), ASHA stopping the trailing two thirds at 15 iterations' worth of samples. It ranks how
# fast a configuration starts to learn, not where it ends (the thesis's runs: ~300 M samples).
note: "1.6 M samples a trial (50 iterations; the thesis trained ~300 M): this ranks how fast a configuration starts to learn, not where it ends."
name: concat_rr  # runs/tune/<name>/, results/tune/<name>/, docs/results/tune/<name>/
algo: ppo-rnn-concat
actuator: learned  # train.py --actuator: the thesis trained with the actuator net
train: RR
configurations: 8  # Optuna suggestions
seeds: 2  # trials per configuration (seed = 0 .. seeds-1)
steps: 1638400  # samples per trial
max_minutes: 30.0  # safety stop per trial
sampler_seed: 0  # the same suggestions in the same order on every invocation: resumable
asha:
  grace_iterations: 15  # no trial is stopped before this many iterations
  reduction_factor: 3
# What one trial asks a cluster for; the local runtime runs one trial at a time regardless.
resources_per_trial: {cpu: 2, gpu: 0}
# train.py --config overrides shared by every trial (the searched keys are set per trial).
config: {}
search:
  gru_layers: [1, 2]
  gru_hidden_size: {low: 8, high: 128, step: 8}
  seq_len: [32, 64, 128, 256]
  learning_rate: {low: 1.0e-4, high: 3.0e-3, log: true}
