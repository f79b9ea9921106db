"""Ground-truth series-elastic model of ANYdrive: the "hardware" of this project.

No real ANYdrive logs exist here, so this model plays the real drive: the data generator logs it,
the learned net is trained to imitate it, and "hardware mode" runs the simulated robot with it.
Per joint, inside every 5 ms physics step it is sub-stepped at 2 kHz (vectorized over N x 12):

    command path   q*_d(t) = q*(t - delay)                       (zero-order-hold transport delay)
    joint PD       tau_des = clip(Kp (q*_d - q) - Kd q_dot, +-80)          (same gains as IdealPD)
    torque loop    tau_cmd = tau_des + P (tau_des - tau_s) - D (omega - q_dot)
    DC motor       tau_cmd clipped by the torque-speed curve at the motor speed omega
    current loop   d tau_m/dt = 2 pi f_i (tau_cmd - tau_m)                 (first-order lag)
    rotor          J omega_dot = tau_m - tau_s - b omega - tau_c tanh(omega / omega_eps)
    spring         tau_s = K_s (theta - q)                       (torque applied to the joint)

theta, omega are the motor side reflected through the gearbox (joint units), so J is the
reflected inertia (armature) and sits behind the spring, as in a real SEA. P and D are derived
from the closed-loop torque bandwidth and damping ratio (see `SeaParams.torque_loop_gains`).
The joint q, q_dot come from the world once per physics step; inside the step q is extrapolated
with q_dot (first-order hold). The returned torque is the spring torque averaged over the step,
clipped to +-80 N m like MuJoCo's actuator forcerange. Sources of every number:
docs/DECISIONS.md (Actuators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from actuator_net.base import check_actuator_inputs
from anymal_sim import constants


@dataclass(frozen=True)
class SeaParams:
    """Ground-truth ANYdrive parameters (same for all 12 joints: identical drives)."""

    kp_nm_per_rad: float = constants.PD_KP_NM_PER_RAD
    kd_nm_s_per_rad: float = constants.PD_KD_NM_S_PER_RAD
    delay_s: float = 0.004  # our assumption: "a few ms"; PACE identifies up to 2 sim steps
    spring_stiffness_nm_per_rad: float = 1000.0  # our assumption (not public); stable at 200 Hz
    reflected_inertia_kg_m2: float = 0.06  # PACE/IsaacLab ANYmal-D armature 0.039-0.089
    torque_bandwidth_hz: float = 80.0  # facts: torque bandwidth "more than 70 Hz"
    torque_damping_ratio: float = 0.7  # our assumption: well-damped torque loop
    current_bandwidth_hz: float = 1000.0  # our assumption: FOC current loop >> torque loop
    viscous_friction_nm_s_per_rad: float = 1.0  # our assumption (motor/gear side)
    coulomb_friction_nm: float = 2.0  # our assumption (gear side)
    coulomb_smoothing_rad_s: float = 0.1  # tanh width: keeps the 2 kHz integration smooth
    saturation_torque_nm: float = constants.SATURATION_TORQUE_NM
    torque_limit_nm: float = constants.TORQUE_LIMIT_NM
    velocity_limit_rad_s: float = constants.VELOCITY_LIMIT_RAD_S
    substep_s: float = 0.0005  # 2 kHz drive update inside each 5 ms physics step

    def __post_init__(self) -> None:
        for name in ("spring_stiffness_nm_per_rad", "reflected_inertia_kg_m2", "substep_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        n = constants.PHYSICS_DT_S / self.substep_s
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"substep_s must divide PHYSICS_DT_S, got {self.substep_s}")
        d = self.delay_s / self.substep_s
        if self.delay_s < 0 or abs(d - round(d)) > 1e-9:
            raise ValueError(
                f"delay_s must be a non-negative multiple of substep_s: {self.delay_s}"
            )
        p, d_gain = self.torque_loop_gains()
        if p < 0 or d_gain < 0:
            raise ValueError("torque bandwidth too low for this spring/inertia (negative gains)")

    @property
    def substeps_per_physics_step(self) -> int:
        return round(constants.PHYSICS_DT_S / self.substep_s)

    @property
    def delay_substeps(self) -> int:
        return round(self.delay_s / self.substep_s)

    def torque_loop_gains(self) -> tuple[float, float]:
        """(P, D) that place the spring-torque loop at the requested bandwidth and damping.

        With q held, J theta'' + (D + b) theta' + (1 + P) K_s theta = (1 + P) tau_des, so
        w_n^2 = (1 + P) K_s / J and 2 zeta w_n J = D + b.
        """
        w_n = 2.0 * math.pi * self.torque_bandwidth_hz
        j = self.reflected_inertia_kg_m2
        p = w_n**2 * j / self.spring_stiffness_nm_per_rad - 1.0
        d = 2.0 * self.torque_damping_ratio * w_n * j - self.viscous_friction_nm_s_per_rad
        return p, d


def dc_motor_torque_limits(
    vel_rad_s: np.ndarray,
    saturation_torque_nm: float = constants.SATURATION_TORQUE_NM,
    torque_limit_nm: float = constants.TORQUE_LIMIT_NM,
    velocity_limit_rad_s: float = constants.VELOCITY_LIMIT_RAD_S,
) -> tuple[np.ndarray, np.ndarray]:
    """IsaacLab DCMotor torque-speed box: (tau_min, tau_max) available at speed `vel_rad_s`."""
    ratio = vel_rad_s / velocity_limit_rad_s
    tau_max = np.clip(saturation_torque_nm * (1.0 - ratio), 0.0, torque_limit_nm)
    tau_min = np.clip(saturation_torque_nm * (-1.0 - ratio), -torque_limit_nm, 0.0)
    return tau_min, tau_max


class SeaActuator:
    """Ground-truth ANYdrive for `num_envs` x 12 joints; implements the `Actuator` protocol.

    Envs just created or reset start in the steady state of their first command (as if the
    drives had been holding it), so a reset robot does not begin with a torque transient.

    Args:
        num_envs: number of robots.
        params: drive parameters.

    """

    mujoco_pd_gains: tuple[float, float] | None = None

    def __init__(self, num_envs: int, params: SeaParams | None = None) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = num_envs
        self.params = params or SeaParams()
        p = self.params
        self._p_gain, self._d_gain = p.torque_loop_gains()
        self._n_sub = p.substeps_per_physics_step
        self._n_delay = p.delay_substeps
        self._h = p.substep_s
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * p.current_bandwidth_hz * self._h)
        shape = (num_envs, constants.NUM_JOINTS)
        self.motor_pos_rad = np.zeros(shape)
        self.motor_vel_rad_s = np.zeros(shape)
        self.motor_torque_nm = np.zeros(shape)
        # Commands at 2 kHz resolution: entry i is the command issued n_delay - i substeps
        # before the current physics step starts, followed by n_sub slots for the new one.
        self._commands = np.zeros((self._n_delay + self._n_sub, *shape))
        self._fresh = np.ones(num_envs, dtype=bool)

    def reset(self, env_ids: np.ndarray) -> None:
        """Forget the drive state of `env_ids`; their next call starts from steady state."""
        self._fresh[np.asarray(env_ids, dtype=np.int64)] = True

    def torques(
        self, joint_targets_rad: np.ndarray, joint_pos_rad: np.ndarray, joint_vel_rad_s: np.ndarray
    ) -> np.ndarray:
        """Advance the drives by one physics step; return the mean joint torque (N, 12) in N m."""
        check_actuator_inputs(
            joint_targets_rad, joint_pos_rad, joint_vel_rad_s, num_envs=self.num_envs
        )
        target, q, qd = joint_targets_rad, joint_pos_rad, joint_vel_rad_s
        if self._fresh.any():
            self._init_steady_state(np.nonzero(self._fresh)[0], target, q, qd)
            self._fresh[:] = False
        p, n_sub, n_delay, h = self.params, self._n_sub, self._n_delay, self._h
        cmds = self._commands
        if n_delay:
            cmds[:n_delay] = cmds[n_sub : n_sub + n_delay].copy()
        cmds[n_delay:] = target
        k_s, inv_j = p.spring_stiffness_nm_per_rad, 1.0 / p.reflected_inertia_kg_m2
        theta, omega, tau_m = self.motor_pos_rad, self.motor_vel_rad_s, self.motor_torque_nm
        tau_sum = np.zeros_like(q)
        pd_offset = -p.kd_nm_s_per_rad * qd
        for s in range(n_sub):
            q_s = q + qd * (s * h)  # joint position extrapolated inside the physics step
            tau_des = np.clip(
                p.kp_nm_per_rad * (cmds[s] - q_s) + pd_offset,
                -p.torque_limit_nm,
                p.torque_limit_nm,
            )
            tau_s = k_s * (theta - q_s)
            tau_sum += tau_s
            tau_cmd = tau_des + self._p_gain * (tau_des - tau_s) - self._d_gain * (omega - qd)
            lo, hi = dc_motor_torque_limits(
                omega, p.saturation_torque_nm, p.torque_limit_nm, p.velocity_limit_rad_s
            )
            tau_m += self._alpha * (np.clip(tau_cmd, lo, hi) - tau_m)
            friction = p.viscous_friction_nm_s_per_rad * omega + p.coulomb_friction_nm * np.tanh(
                omega / p.coulomb_smoothing_rad_s
            )
            omega += h * inv_j * (tau_m - tau_s - friction)  # semi-implicit Euler
            theta += h * omega
        tau = tau_sum / n_sub
        return np.clip(tau, -p.torque_limit_nm, p.torque_limit_nm)

    def _init_steady_state(
        self, ids: np.ndarray, target: np.ndarray, q: np.ndarray, qd: np.ndarray
    ) -> None:
        """Drive state that has been holding `target` while the joint moves at q_dot."""
        p = self.params
        tau = np.clip(
            p.kp_nm_per_rad * (target[ids] - q[ids]) - p.kd_nm_s_per_rad * qd[ids],
            -p.torque_limit_nm,
            p.torque_limit_nm,
        )
        omega = qd[ids]
        friction = p.viscous_friction_nm_s_per_rad * omega + p.coulomb_friction_nm * np.tanh(
            omega / p.coulomb_smoothing_rad_s
        )
        # Loop equilibrium: tau_m = tau_s + friction and tau_m = tau + P (tau - tau_s).
        tau_s = tau - friction / (1.0 + self._p_gain)
        self.motor_pos_rad[ids] = q[ids] + tau_s / p.spring_stiffness_nm_per_rad
        self.motor_vel_rad_s[ids] = omega
        self.motor_torque_nm[ids] = tau_s + friction
        self._commands[:, ids] = target[ids]
