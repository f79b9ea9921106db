"""Reset randomization of the standard ANYmal C task (IsaacLab `reset_base`, `reset_robot_joints`).

A pure function of a random generator: the env and the simulator node's reset service both use it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anymal_sim import constants


@dataclass(frozen=True)
class ResetRandomization:
    xy_half_range_m: float = 0.5
    yaw_half_range_rad: float = np.pi
    velocity_half_range: float = 0.5  # m/s and rad/s, each of the 6 base velocity components
    joint_scale_range: tuple[float, float] = (0.5, 1.5)  # q = default * U(lo, hi)


def _quat_from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def sample_reset_state(
    rng: np.random.Generator,
    num: int,
    cfg: ResetRandomization | None = None,
    spawn_height_m: float = constants.SPAWN_HEIGHT_M,
) -> dict[str, np.ndarray]:
    """Keyword arguments for `BatchWorld.reset` for `num` robots (cfg=None: no randomization)."""
    if cfg is None:
        return {
            "base_pos": np.tile([0.0, 0.0, spawn_height_m], (num, 1)),
            "base_quat_wxyz": np.tile([1.0, 0.0, 0.0, 0.0], (num, 1)),
            "base_lin_vel_w": np.zeros((num, 3)),
            "base_ang_vel_b": np.zeros((num, 3)),
            "joint_pos_rad": np.tile(constants.DEFAULT_JOINT_POS_RAD, (num, 1)),
        }
    xy = rng.uniform(-cfg.xy_half_range_m, cfg.xy_half_range_m, (num, 2))
    yaw = rng.uniform(-cfg.yaw_half_range_rad, cfg.yaw_half_range_rad, num)
    zeros = np.zeros(num)
    v = cfg.velocity_half_range
    scale = rng.uniform(*cfg.joint_scale_range, (num, constants.NUM_JOINTS))
    return {
        "base_pos": np.column_stack([xy, np.full(num, spawn_height_m)]),
        "base_quat_wxyz": _quat_from_euler(zeros, zeros, yaw),
        "base_lin_vel_w": rng.uniform(-v, v, (num, 3)),
        "base_ang_vel_b": rng.uniform(-v, v, (num, 3)),
        "joint_pos_rad": constants.DEFAULT_JOINT_POS_RAD * scale,
    }
