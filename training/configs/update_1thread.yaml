# The setting the shipped ppo_rnn_concat_rr policy was trained with (before update_threads
# existed): one torch thread for the PPO update too. Used for its same-budget PPO baseline.
runner:
  update_threads: 1
