"""The joint PD law, once: tau = kp (q* - q) - kd q_dot, clipped to +-TORQUE_LIMIT_NM.

Used by the ideal-PD actuator model (`actuator_net.ideal_pd.IdealPD`) and by the simulator's
safe torque ("hold": the same PD toward the default pose); MuJoCo's built-in position actuator
(`BatchWorld.set_pd_mode`) applies the same law inside its step.
"""

from __future__ import annotations

import numpy as np

from anymal_sim import constants


def pd_torque(
    target_rad: np.ndarray,
    pos_rad: np.ndarray,
    vel_rad_s: np.ndarray,
    kp: float = constants.PD_KP_NM_PER_RAD,
    kd: float = constants.PD_KD_NM_S_PER_RAD,
    torque_limit_nm: float = constants.TORQUE_LIMIT_NM,
) -> np.ndarray:
    """Joint torques (N m) of the PD law for any broadcastable shapes."""
    tau = kp * (target_rad - pos_rad) - kd * vel_rad_s
    return np.clip(tau, -torque_limit_nm, torque_limit_nm)
