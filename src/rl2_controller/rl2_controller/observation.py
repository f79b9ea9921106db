"""The policy observation: one layout and one builder for training, evaluation and the node.

Layout (thesis Table 3.1, IsaacLab order): base lin vel (3, base frame), base ang vel (3),
projected gravity (3), command vx, vy, wz (3), joint pos - default (12), joint vel (12),
previous raw action (12) = 48; PPO-Sensor appends the 187-point height scan = 235.

Variants (`OBSERVATIONS`): "with_lin_vel" is the thesis's 48-D vector; "no_lin_vel" (45-D) drops
the base linear velocity, which a real robot's proprioception does not measure without a state
estimator. The variant is recorded in every export, so the node builds the vector it was
trained on.

The critic of the asymmetric actor-critic also reads `PRIVILEGED_TERMS`: simulator truths that
the robot never senses (the ground's friction, contact forces, slip, the true base state). They
exist only in training; exports hold the actor alone.
"""

from __future__ import annotations

import numpy as np

from anymal_sim import constants
from anymal_sim.array_namespace import Array, concat_float32, like

OBS_TERMS: tuple[tuple[str, int], ...] = (
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
    ("projected_gravity", 3),
    ("velocity_command", 3),
    ("joint_pos", constants.NUM_JOINTS),
    ("joint_vel", constants.NUM_JOINTS),
    ("last_action", constants.NUM_JOINTS),
)
HEIGHT_SCAN_POINTS = 187  # IsaacLab's 1.6 m x 1.0 m grid at 0.1 m (terrain_manager.height_scan)
HEIGHT_SCAN_TERM: tuple[str, int] = ("height_scan", HEIGHT_SCAN_POINTS)
PROPRIO_OBS_DIM: int = sum(n for _, n in OBS_TERMS)  # 48
SENSOR_OBS_DIM: int = PROPRIO_OBS_DIM + HEIGHT_SCAN_TERM[1]  # 235

# Observation variants: name -> the proprioceptive terms it keeps, in layout order.
DEFAULT_OBSERVATION = "with_lin_vel"
OBSERVATIONS: dict[str, tuple[tuple[str, int], ...]] = {
    "with_lin_vel": OBS_TERMS,
    "no_lin_vel": tuple(t for t in OBS_TERMS if t[0] != "base_lin_vel"),
}
NO_LIN_VEL_OBS_DIM: int = PROPRIO_OBS_DIM - 3  # 45

# Privileged critic inputs (training only), in layout order. Forces in N, speeds in m/s.
PRIVILEGED_TERMS: tuple[tuple[str, int], ...] = (
    ("friction_static", 1),  # the (static, dynamic) pair of the condition in force
    ("friction_dynamic", 1),
    ("foot_normal_force", 4),  # LF, RF, LH, RH
    ("foot_slip_speed", 4),  # tangential foot speed while in contact, else 0
    ("foot_contact", 4),  # 1.0 where the normal force exceeds the contact threshold
    ("base_height", 1),  # above the ground under the robot's origin tile, m
    ("base_lin_vel_true", 3),  # noise-free, base frame
    ("base_ang_vel_true", 3),
    ("last_push", 3),  # world-frame xy velocity kick of the last push, and s since it (<= 5)
)
PRIVILEGED_DIM: int = sum(n for _, n in PRIVILEGED_TERMS)  # 24 (+187 with the height scan)
LAST_PUSH_AGE_CAP_S = 5.0

# What the ground estimator predicts (supervised head, rl2_controller.networks).
ESTIMATOR_OUTPUTS: tuple[str, ...] = ("mu", "base_lin_vel_x", "base_lin_vel_y", "base_lin_vel_z")


def check_observation(name: str) -> str:
    """`name` if it is a known observation variant, else a ValueError naming the choices."""
    if name not in OBSERVATIONS:
        raise ValueError(
            f"unknown observation variant {name!r}; expected one of {list(OBSERVATIONS)}"
        )
    return name


def proprio_dim(observation: str = DEFAULT_OBSERVATION) -> int:
    """Size of the proprioceptive part of `observation` (48 or 45)."""
    return sum(n for _, n in OBSERVATIONS[check_observation(observation)])


def obs_dim(observation: str = DEFAULT_OBSERVATION, with_height_scan: bool = False) -> int:
    """Size of the policy observation of `observation` (+187 with the height scan)."""
    return proprio_dim(observation) + (HEIGHT_SCAN_POINTS if with_height_scan else 0)


def privileged_dim(with_height_scan: bool = False) -> int:
    return PRIVILEGED_DIM + (HEIGHT_SCAN_POINTS if with_height_scan else 0)


def privileged_layout(with_height_scan: bool = False) -> list[tuple[str, int, int]]:
    """[(term, start, stop), ...] of the critic's privileged vector."""
    terms = list(PRIVILEGED_TERMS) + ([HEIGHT_SCAN_TERM] if with_height_scan else [])
    return _ranges(terms)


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


def _ranges(terms: list[tuple[str, int]]) -> list[tuple[str, int, int]]:
    out, start = [], 0
    for name, size in terms:
        out.append((name, start, start + size))
        start += size
    return out


def obs_layout(
    with_height_scan: bool = False, observation: str = DEFAULT_OBSERVATION
) -> list[tuple[str, int, int]]:
    """[(term, start, stop), ...] index ranges of each term in the observation vector."""
    terms = list(OBSERVATIONS[check_observation(observation)])
    return _ranges(terms + ([HEIGHT_SCAN_TERM] if with_height_scan else []))


def noise_scale_vector(
    with_height_scan: bool = False, observation: str = DEFAULT_OBSERVATION
) -> np.ndarray:
    """Per-dimension noise half-widths in layout order."""
    return np.concatenate(
        [
            np.full(stop - start, OBS_NOISE[name])
            for name, start, stop in obs_layout(with_height_scan, observation)
        ]
    )


def build_observation(
    base_lin_vel_b: Array,
    base_ang_vel_b: Array,
    projected_gravity_b: Array,
    velocity_command: Array,
    joint_pos_rad: Array,
    joint_vel_rad_s: Array,
    last_action: Array,
    height_scan: Array | None = None,
    observation: str = DEFAULT_OBSERVATION,
) -> Array:
    """Concatenate the terms into (N, obs_dim) float32 (joints in JOINT_NAMES order).

    `observation` "no_lin_vel" leaves out `base_lin_vel_b` (45-D, 232-D with the scan). numpy
    inputs give a numpy array, torch tensors a tensor on their device.
    """
    check_observation(observation)
    parts = [] if observation == "no_lin_vel" else [base_lin_vel_b]
    parts += [
        base_ang_vel_b,
        projected_gravity_b,
        velocity_command,
        joint_pos_rad - like(constants.DEFAULT_JOINT_POS_RAD, joint_pos_rad),
        joint_vel_rad_s,
        last_action,
    ]
    if height_scan is not None:
        parts.append(height_scan)
    obs = concat_float32(parts, axis=-1)
    expected = obs_dim(observation, height_scan is not None)
    if obs.shape[1] != expected:
        raise ValueError(f"observation has {obs.shape[1]} dims, expected {expected}")
    return obs
