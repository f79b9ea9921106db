"""Alias of training.task.velocity_commands for anymal_bringup.sim2sim (L2 in DECISIONS.md).

Delete it once sim2sim imports training.task.velocity_commands.
"""

from training.task.velocity_commands import CommandConfig, VelocityCommand

__all__ = ["CommandConfig", "VelocityCommand"]
