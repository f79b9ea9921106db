"""Velocity commands of the standard task (IsaacLab `UniformVelocityCommand`, no heading mode)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CommandConfig:
    lin_vel_x_m_s: tuple[float, float] = (-1.0, 1.0)
    lin_vel_y_m_s: tuple[float, float] = (-1.0, 1.0)
    ang_vel_z_rad_s: tuple[float, float] = (-1.0, 1.0)
    resampling_time_s: float = 10.0
    standing_probability: float = 0.02


class VelocityCommand:
    """Per-env (vx, vy, wz) command, redrawn at reset and every `resampling_time_s`."""

    def __init__(self, cfg: CommandConfig, num_envs: int, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.command = np.zeros((num_envs, 3))
        self.time_left_s = np.zeros(num_envs)
        self.scale = 1.0  # curriculum factor on the ranges (1.0 = the task's ranges)

    def resample(self, env_ids: np.ndarray) -> None:
        ids = np.asarray(env_ids, dtype=np.int64)
        n = ids.size
        if n == 0:
            return
        c = self.cfg
        s = self.scale
        cmd = np.column_stack(
            [
                self.rng.uniform(*c.lin_vel_x_m_s, n) * s,
                self.rng.uniform(*c.lin_vel_y_m_s, n) * s,
                self.rng.uniform(*c.ang_vel_z_rad_s, n) * s,
            ]
        )
        cmd[self.rng.random(n) < c.standing_probability] = 0.0
        self.command[ids] = cmd
        self.time_left_s[ids] = c.resampling_time_s

    def step(self, dt_s: float) -> None:
        self.time_left_s -= dt_s
        self.resample(np.nonzero(self.time_left_s <= 0)[0])
