"""The actuator interface every joint-target-to-torque model implements.

The locomotion env calls `torques` once per physics step (200 Hz) for all envs x 12 joints, and
`reset` for envs that start a new episode (models with memory clear their per-env state).
A model that is an ideal PD (`actuator_net.ideal_pd.IdealPD`) may instead declare
`mujoco_pd_gains`: the env then lets MuJoCo run the PD inside its physics step, which is
mathematically identical and lets one C++ call advance all 4 substeps.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from anymal_sim import constants


class Actuator(Protocol):
    #: (kp, kd) if this model is exactly an ideal PD with +-TORQUE_LIMIT_NM clipping, else None.
    mujoco_pd_gains: tuple[float, float] | None

    def reset(self, env_ids: np.ndarray) -> None: ...

    def torques(
        self, joint_targets_rad: np.ndarray, joint_pos_rad: np.ndarray, joint_vel_rad_s: np.ndarray
    ) -> np.ndarray: ...


def check_actuator_inputs(*arrays: np.ndarray, num_envs: int | None = None) -> None:
    """Raise ValueError unless every array is finite with shape (N, 12) and a common N."""
    shape = arrays[0].shape
    for a in arrays:
        if a.ndim != 2 or a.shape[1] != constants.NUM_JOINTS:
            raise ValueError(
                f"actuator inputs must have shape (N, {constants.NUM_JOINTS}), got {a.shape}"
            )
        if a.shape != shape:
            raise ValueError(f"actuator inputs disagree in shape: {shape} vs {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("actuator input contains NaN or Inf")
    if num_envs is not None and shape[0] != num_envs:
        raise ValueError(f"actuator expects {num_envs} envs, got {shape[0]}")
