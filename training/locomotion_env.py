"""Alias of training.task.locomotion_env for the callers outside training/ (L2 in DECISIONS.md).

anymal_bringup.sim2sim, anymal_bringup.eval_video and tests/terrain_manager still import this
path; delete the alias once they import training.task.locomotion_env.
"""

from training.task.locomotion_env import EnvConfig, LocomotionEnv, PushConfig

__all__ = ["EnvConfig", "LocomotionEnv", "PushConfig"]
