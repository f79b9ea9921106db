# Defaults for --algo ppo-rnn-concat. The thesis GRU config (Table 3.5) comes from code
# (rl2_controller.networks.default_model) and the PPO hyper-parameters are the rsl_rl ANYmal C
# ones (training.rl.ppo.PPOConfig). Set here: the CPU-budget remedies, identical for all three
# algorithms so comparisons stay fair (docs/DECISIONS.md, Learning, says why each is kept).
env:
  friction: RR
  only_positive_rewards: false  # the clip is done by the runner, after the penalty scaling
model:
  init_noise_std: 0.5  # 1.0 made 50-65 % of early episodes end in a fall
runner:
  num_envs: 256
  num_steps_per_env: 128  # = Concat's sequence length, 2 x Hidden's
  max_minutes: 80.0
  save_interval_minutes: 5.0
  clip_reward_at_zero: true  # legged_gym only_positive_rewards
  penalty_scale_start: 0.1  # penalty-weight curriculum: 0.1 -> 1.0 ...
  penalty_scale_ramp_env_steps: 12000000  # ... over the first 12 M samples
