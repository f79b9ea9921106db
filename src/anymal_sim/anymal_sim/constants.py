"""The single definition of ANYmal C names, timing and pose used by every package.

Training, the ROS nodes and the tests import these; nothing else may restate them.
Joint order is ANYbotics' leg-major order: LF, RF, LH, RH x (HAA, HFE, KFE).
"""

from __future__ import annotations

import numpy as np

from anymal_sim.array_namespace import is_torch, like

LEG_NAMES: tuple[str, ...] = ("LF", "RF", "LH", "RH")
JOINT_KINDS: tuple[str, ...] = ("HAA", "HFE", "KFE")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{kind}" for leg in LEG_NAMES for kind in JOINT_KINDS)
NUM_JOINTS: int = len(JOINT_NAMES)
FOOT_NAMES: tuple[str, ...] = tuple(f"{leg}_FOOT" for leg in LEG_NAMES)
THIGH_NAMES: tuple[str, ...] = tuple(f"{leg}_THIGH" for leg in LEG_NAMES)
BASE_BODY: str = "base"
GROUND_GEOM: str = "ground"

# Timing: 200 Hz physics, 50 Hz policy, 20 s episodes (IsaacLab / legged_gym ANYmal C task).
PHYSICS_DT_S: float = 0.005
DECIMATION: int = 4
POLICY_DT_S: float = PHYSICS_DT_S * DECIMATION
EPISODE_LENGTH_S: float = 20.0
EPISODE_LENGTH_STEPS: int = round(EPISODE_LENGTH_S / POLICY_DT_S)

# Default standing pose (rad) and spawn height (m).
_DEFAULT_BY_KIND = {
    "HAA": {"F": 0.0, "H": 0.0},
    "HFE": {"F": 0.4, "H": -0.4},
    "KFE": {"F": -0.8, "H": 0.8},
}
DEFAULT_JOINT_POS_RAD: np.ndarray = np.array(
    [_DEFAULT_BY_KIND[name[3:]][name[1]] for name in JOINT_NAMES], dtype=np.float64
)
DEFAULT_JOINT_POS_RAD.setflags(write=False)
SPAWN_HEIGHT_M: float = 0.6

# Action: joint target = default pose + ACTION_SCALE * raw action.
ACTION_SCALE: float = 0.5

# ANYdrive limits (URDF and IsaacLab DC-motor model).
TORQUE_LIMIT_NM: float = 80.0
SATURATION_TORQUE_NM: float = 120.0
VELOCITY_LIMIT_RAD_S: float = 7.5

# Ideal PD used by legged_gym for ANYmal C when the actuator net is off.
PD_KP_NM_PER_RAD: float = 80.0
PD_KD_NM_S_PER_RAD: float = 2.0

FOOT_RADIUS_M: float = 0.03
# A foot counts as in contact above this normal force (IsaacLab contact sensor threshold).
CONTACT_FORCE_THRESHOLD_N: float = 1.0
# A foot down for less than this share of the time is a leg held up: a walk on three legs.
HELD_UP_FOOT_DOWN_FRACTION: float = 0.05

GRAVITY_M_S2: float = 9.81


def joint_targets_from_action(action: np.ndarray) -> np.ndarray:
    """Map a raw policy action (..., 12) to joint position targets in rad (numpy or torch)."""
    if is_torch(action):
        return like(DEFAULT_JOINT_POS_RAD, action) + ACTION_SCALE * action
    return DEFAULT_JOINT_POS_RAD + ACTION_SCALE * np.asarray(action)
