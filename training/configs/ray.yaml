# What one campaign trial asks a Ray cluster for (`campaign.py --address ...`). One run = one
# train.py: MuJoCo's rollout threads (env.nthread) plus the PPO update's torch threads
# (runner.update_threads, 2). Ray runs as many trials at once as the cluster's CPUs allow. The
# local runtime (no --address) ignores this and runs one trial at a time.
resources_per_trial:
  cpu: 2
  gpu: 0
