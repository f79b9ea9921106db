"""The policy observation: one layout and one builder for training, evaluation and the node.

Layout (thesis Table 3.1, IsaacLab order): base lin vel (3, base frame), base ang vel (3),
projected gravity (3), command vx, vy, wz (3), joint pos - default (12), joint vel (12),
previous raw action (12) = 48; PPO-Sensor appends the 187-point height scan = 235.
"""

from __future__ import annotations

import numpy as np

from anymal_sim import constants as C

OBS_TERMS: tuple[tuple[str, int], ...] = (
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
    ("projected_gravity", 3),
    ("velocity_command", 3),
    ("joint_pos", C.NUM_JOINTS),
    ("joint_vel", C.NUM_JOINTS),
    ("last_action", C.NUM_JOINTS),
)
HEIGHT_SCAN_TERM: tuple[str, int] = ("height_scan", 187)
PROPRIO_OBS_DIM: int = sum(n for _, n in OBS_TERMS)  # 48
SENSOR_OBS_DIM: int = PROPRIO_OBS_DIM + HEIGHT_SCAN_TERM[1]  # 235

# Additive uniform noise half-widths used in training (IsaacLab policy group corruption).
OBS_NOISE: dict[str, float] = {
    "base_lin_vel": 0.1,
    "base_ang_vel": 0.2,
    "projected_gravity": 0.05,
    "velocity_command": 0.0,
    "joint_pos": 0.01,
    "joint_vel": 1.5,
    "last_action": 0.0,
    "height_scan": 0.1,
}


def obs_layout(with_height_scan: bool = False) -> list[tuple[str, int, int]]:
    """[(term, start, stop), ...] index ranges of each term in the observation vector."""
    terms = list(OBS_TERMS) + ([HEIGHT_SCAN_TERM] if with_height_scan else [])
    out, start = [], 0
    for name, size in terms:
        out.append((name, start, start + size))
        start += size
    return out


def noise_scale_vector(with_height_scan: bool = False) -> np.ndarray:
    """Per-dimension noise half-widths in layout order."""
    return np.concatenate(
        [
            np.full(stop - start, OBS_NOISE[name])
            for name, start, stop in obs_layout(with_height_scan)
        ]
    )


def build_observation(
    base_lin_vel_b: np.ndarray,
    base_ang_vel_b: np.ndarray,
    projected_gravity_b: np.ndarray,
    velocity_command: np.ndarray,
    joint_pos_rad: np.ndarray,
    joint_vel_rad_s: np.ndarray,
    last_action: np.ndarray,
    height_scan: np.ndarray | None = None,
) -> np.ndarray:
    """Concatenate the terms into (N, 48) or (N, 235) float32 (joints in JOINT_NAMES order)."""
    parts = [
        base_lin_vel_b,
        base_ang_vel_b,
        projected_gravity_b,
        velocity_command,
        joint_pos_rad - C.DEFAULT_JOINT_POS_RAD,
        joint_vel_rad_s,
        last_action,
    ]
    if height_scan is not None:
        parts.append(height_scan)
    obs = np.concatenate(parts, axis=-1, dtype=np.float32)
    expected = PROPRIO_OBS_DIM if height_scan is None else SENSOR_OBS_DIM
    if obs.shape[1] != expected:
        raise ValueError(f"observation has {obs.shape[1]} dims, expected {expected}")
    return obs
