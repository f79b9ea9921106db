"""rl2_controller: the policy task (observation, rewards), networks, checkpoints, node."""
