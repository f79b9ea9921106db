"""Random pushes (thesis Table 3.1): a base-velocity kick every U(interval) s per robot.

The kick's value and age are simulator truths that the asymmetric critic reads
(`rl2_controller.observation.PRIVILEGED_TERMS`), so they live beside the timer that makes them.
"""

from __future__ import annotations

import numpy as np

from anymal_sim.array_namespace import Array, like, zeros
from rl2_controller import observation as obs_lib
from training.task.env_config import PushConfig


class RandomPushes:
    """Per-robot push timers on the host; the last kick (world xy, m/s) and its age on `ref`'s
    device, the age capped at LAST_PUSH_AGE_CAP_S ("long ago").
    """

    def __init__(self, cfg: PushConfig, num_envs: int, rng: np.random.Generator, ref: Array):
        self.cfg, self.rng, self._ref = cfg, rng, ref
        self.time_left_s = np.zeros(num_envs)  # host timer
        self.last_push_w = zeros((num_envs, 2), ref)
        self.time_since_push_s = zeros((num_envs,), ref) + obs_lib.LAST_PUSH_AGE_CAP_S

    def reset(self, host_ids: np.ndarray, ids: Array) -> None:
        """A new episode: a fresh timer, and no push yet."""
        self.time_left_s[host_ids] = self.rng.uniform(*self.cfg.interval_s, host_ids.size)
        self.last_push_w[ids] = 0.0
        self.time_since_push_s[ids] = obs_lib.LAST_PUSH_AGE_CAP_S

    def step(self, world, dt_s: float) -> None:
        """Advance the timers by `dt_s` and kick the robots whose timer ran out."""
        if not self.cfg.enabled:
            return
        self.time_since_push_s = (self.time_since_push_s + dt_s).clip(
            None, obs_lib.LAST_PUSH_AGE_CAP_S
        )
        self.time_left_s -= dt_s
        due = np.nonzero(self.time_left_s <= 0)[0]
        if due.size:
            v = self.cfg.velocity_half_range_m_s
            kick = np.zeros((due.size, 3))
            kick[:, 0:2] = self.rng.uniform(-v, v, (due.size, 2))
            world.add_base_velocity_w(due, kick)
            at = like(due, self._ref, "int64")
            self.last_push_w[at] = like(kick[:, 0:2], self._ref)
            self.time_since_push_s[at] = 0.0
            self.time_left_s[due] = self.rng.uniform(*self.cfg.interval_s, due.size)
