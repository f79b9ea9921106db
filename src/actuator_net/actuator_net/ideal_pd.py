"""The ideal PD actuator: the joint PD law of `anymal_sim.pd` behind the `Actuator` interface."""

from __future__ import annotations

import numpy as np

from actuator_net.base import check_actuator_inputs
from anymal_sim import constants
from anymal_sim.pd import pd_torque


class IdealPD:
    """tau = kp (q* - q) - kd q_dot, clipped to +-80 N m (legged_gym's ANYmal C fallback)."""

    def __init__(
        self,
        kp: float = constants.PD_KP_NM_PER_RAD,
        kd: float = constants.PD_KD_NM_S_PER_RAD,
        torque_limit_nm: float = constants.TORQUE_LIMIT_NM,
    ) -> None:
        self.kp, self.kd, self.torque_limit_nm = kp, kd, torque_limit_nm
        self.mujoco_pd_gains = (kp, kd) if torque_limit_nm == constants.TORQUE_LIMIT_NM else None

    def reset(self, env_ids: np.ndarray) -> None:
        """Stateless: nothing to clear."""

    def torques(
        self, joint_targets_rad: np.ndarray, joint_pos_rad: np.ndarray, joint_vel_rad_s: np.ndarray
    ) -> np.ndarray:
        check_actuator_inputs(joint_targets_rad, joint_pos_rad, joint_vel_rad_s)
        return pd_torque(
            joint_targets_rad, joint_pos_rad, joint_vel_rad_s,
            self.kp, self.kd, self.torque_limit_nm,
        )  # fmt: skip
