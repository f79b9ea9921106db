"""Reward terms of the thesis (Table 3.2, IsaacLab kernels): one small function per term.

Each function returns the unscaled per-env value; `RewardWeights` holds the weights, and the
total is sum(weight * value * POLICY_DT_S) (thesis Eq. 3-9). The same functions score training
episodes and recorded slip-test bags, so "episode return" means the same thing everywhere.

Five gait terms are not the thesis's (docs/DECISIONS.md V9, V11, V12): `feet_slide`,
`feet_slide_grip`, `base_height_l2`, `feet_held_up` and `feet_stance_balance`.
Their weights default to 0, and a term with weight 0 is not computed or logged at all, so the
thesis reward, its logs and its tables are unchanged unless a config asks for them.

Every function takes numpy arrays (CPU path, bags) or torch tensors (the device-resident Warp
path) and returns the same kind: one definition for both (`anymal_sim.array_namespace`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from anymal_sim import constants
from anymal_sim.array_namespace import Array, array_namespace, is_torch, to_float, zeros

TRACKING_STD: float = 0.5  # sqrt(0.25), IsaacLab std for both tracking kernels
FEET_AIR_TIME_THRESHOLD_S: float = 0.5
FEET_AIR_TIME_MIN_COMMAND_M_S: float = 0.1


@dataclass(frozen=True)
class RewardWeights:
    """Thesis Table 3.2 (= IsaacLab rough ANYmal C defaults)."""

    track_lin_vel_xy_exp: float = 1.0
    track_ang_vel_z_exp: float = 0.5
    lin_vel_z_l2: float = -2.0
    ang_vel_xy_l2: float = -0.05
    dof_torques_l2: float = -1.0e-5
    dof_acc_l2: float = -2.5e-7
    action_rate_l2: float = -0.01
    feet_air_time: float = 0.125
    undesired_contacts: float = -1.0
    # Not in the thesis (V9); active only with a non-zero weight.
    feet_slide: float = 0.0
    feet_slide_grip: float = 0.0
    base_height_l2: float = 0.0
    feet_held_up: float = 0.0
    feet_stance_balance: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """The active terms: every thesis term, and a gait term only if its weight is not 0."""
        return {k: v for k, v in asdict(self).items() if k not in GAIT_TERMS or v != 0.0}


GAIT_TERMS = (
    "feet_slide",
    "feet_slide_grip",
    "base_height_l2",
    "feet_held_up",
    "feet_stance_balance",
)
BASE_HEIGHT_TARGET_M: float = 0.52  # walking height to hold (nominal stance 0.55 m)
FOOT_HELD_UP_S: float = 1.0  # a swing lasts ~0.3 s; a foot in the air longer is held up (V12)
STANCE_SHARE_TIME_CONSTANT_S: float = 1.0  # ~2 strides: smooths one step, not a held leg (V12)


def track_lin_vel_xy_exp(command: Array, base_lin_vel_b: Array) -> Array:
    err = ((command[:, 0:2] - base_lin_vel_b[:, 0:2]) ** 2).sum(1)
    return array_namespace(err).exp(-err / TRACKING_STD**2)


def track_ang_vel_z_exp(command: Array, base_ang_vel_b: Array) -> Array:
    err = (command[:, 2] - base_ang_vel_b[:, 2]) ** 2
    return array_namespace(err).exp(-err / TRACKING_STD**2)


def lin_vel_z_l2(base_lin_vel_b: Array) -> Array:
    return base_lin_vel_b[:, 2] ** 2


def ang_vel_xy_l2(base_ang_vel_b: Array) -> Array:
    return (base_ang_vel_b[:, 0:2] ** 2).sum(1)


def dof_torques_l2(joint_torque_nm: Array) -> Array:
    return (joint_torque_nm**2).sum(1)


def dof_acc_l2(joint_acc_rad_s2: Array) -> Array:
    return (joint_acc_rad_s2**2).sum(1)


def action_rate_l2(action: Array, last_action: Array) -> Array:
    return ((action - last_action) ** 2).sum(1)


def feet_air_time(first_contact: Array, last_air_time_s: Array, command: Array) -> Array:
    """Sum over feet of (air time - 0.5 s) at touchdown; zero for near-zero commands."""
    reward = ((last_air_time_s - FEET_AIR_TIME_THRESHOLD_S) * first_contact).sum(1)
    speed = array_namespace(command).sqrt((command[:, 0:2] ** 2).sum(1))
    return reward * (speed > FEET_AIR_TIME_MIN_COMMAND_M_S)


def undesired_contacts(thigh_contacts: Array, like: Array | None = None) -> Array:
    """Thighs touching the ground, as a float of `like`'s type (float64 numpy without)."""
    return to_float(thigh_contacts.sum(1), like)


def feet_slide(foot_contact_slip_m_s: Array) -> Array:
    """Sum over feet of the contact point's xy speed while the foot touches the ground (m/s)."""
    return foot_contact_slip_m_s.sum(1)


def feet_slide_grip(foot_contact_slip_m_s: Array, ground_friction: Array) -> Array:
    """`feet_slide` times the ground's Coulomb coefficient (V11): slip where the ground grips.

    Sliding on ice cannot be helped and a uniform weight mostly punishes it (RR's mean coefficient
    is 1/3); mu * v is the friction power per newton of load, so this term is the scuffing that
    grip could have prevented. `ground_friction`: (N,) coefficient under each env.
    """
    return foot_contact_slip_m_s.sum(1) * ground_friction


def base_height_l2(base_height_m: Array, target_m: float = BASE_HEIGHT_TARGET_M) -> Array:
    """Squared distance of the base height above the ground from `target_m` (m^2)."""
    return (base_height_m - target_m) ** 2


def feet_held_up(air_time_s: Array, limit_s: float = FOOT_HELD_UP_S) -> Array:
    """Number of feet that have been in the air for longer than `limit_s` (V12).

    The slip terms are paid per stance foot, so a gait on three legs slides less; nothing in the
    thesis's reward stops a policy from holding one leg up for a whole episode.
    """
    return to_float((air_time_s > limit_s).sum(1), air_time_s)


def feet_stance_balance(stance_share: Array) -> Array:
    """Variance over the four feet of each foot's recent share of time on the ground (V12).

    0 for any gait that uses the feet alike (trot, pace, standing); a leg held up or only
    tapped makes its share small and the variance large, where `feet_held_up` cannot see a
    foot that touches down once a second.
    """
    return stance_share.var(1, correction=0) if is_torch(stance_share) else stance_share.var(1)


class StanceShare:
    """Per-foot exponential average of "foot down" (1) or "foot up" (0) at the policy rate."""

    def __init__(
        self,
        num_envs: int,
        num_feet: int = len(constants.FOOT_NAMES),
        like: Array | None = None,
        time_constant_s: float = STANCE_SHARE_TIME_CONSTANT_S,
    ) -> None:
        self.share = zeros((num_envs, num_feet), like)
        self.share += 1.0  # a robot starts standing on all four feet
        self.time_constant_s = time_constant_s

    def reset(self, env_ids: Array) -> None:
        self.share[env_ids] = 1.0

    def update(self, in_contact: Array, dt_s: float) -> Array:
        down = to_float(in_contact, self.share)
        self.share += (down - self.share) * (dt_s / self.time_constant_s)
        return self.share


class FeetAirTime:
    """Per-foot air timers at the policy rate (IsaacLab contact sensor semantics)."""

    def __init__(
        self, num_envs: int, num_feet: int = len(constants.FOOT_NAMES), like: Array | None = None
    ) -> None:
        """`like`: an array of the kind, device and float type to keep the timers in."""
        self.air_time_s = zeros((num_envs, num_feet), like)
        self.last_air_time_s = zeros((num_envs, num_feet), like)

    def reset(self, env_ids: Array) -> None:
        for a in (self.air_time_s, self.last_air_time_s):
            a[env_ids] = 0.0

    def update(self, in_contact: Array, dt_s: float) -> tuple[Array, Array]:
        """Advance by dt; return (first_contact bool (N,4), last_air_time_s (N,4))."""
        xp = array_namespace(in_contact, self.air_time_s)
        first_contact = in_contact & (self.air_time_s > 0)
        self.last_air_time_s = xp.where(
            first_contact, self.air_time_s + dt_s, self.last_air_time_s
        )
        self.air_time_s = xp.where(in_contact, 0.0, self.air_time_s + dt_s)
        return first_contact, self.last_air_time_s


def reward_terms(
    weights: RewardWeights,
    command: Array,
    base_lin_vel_b: Array,
    base_ang_vel_b: Array,
    joint_torque_nm: Array,
    joint_acc_rad_s2: Array,
    action: Array,
    last_action: Array,
    first_contact: Array,
    last_air_time_s: Array,
    thigh_contacts: Array,
    dt_s: float = constants.POLICY_DT_S,
    foot_contact_slip_m_s: Array | None = None,
    base_height_m: Array | None = None,
    base_height_target_m: float = BASE_HEIGHT_TARGET_M,
    ground_friction: Array | None = None,
    air_time_s: Array | None = None,
    stance_share: Array | None = None,
) -> dict[str, Array]:
    """Every active term already multiplied by its weight and dt; their sum is the step reward.

    The gait terms need their inputs only when their weight is not 0 (else a ValueError).
    """
    active = weights.as_dict()
    gait_inputs = {
        "feet_slide": (foot_contact_slip_m_s,),
        "feet_slide_grip": (foot_contact_slip_m_s, ground_friction),
        "base_height_l2": (base_height_m,),
        "feet_held_up": (air_time_s,),
        "feet_stance_balance": (stance_share,),
    }
    missing = [k for k in GAIT_TERMS if k in active and any(x is None for x in gait_inputs[k])]
    if missing:
        raise ValueError(f"reward terms {missing} have a weight but no input")
    raw = {
        "track_lin_vel_xy_exp": track_lin_vel_xy_exp(command, base_lin_vel_b),
        "track_ang_vel_z_exp": track_ang_vel_z_exp(command, base_ang_vel_b),
        "lin_vel_z_l2": lin_vel_z_l2(base_lin_vel_b),
        "ang_vel_xy_l2": ang_vel_xy_l2(base_ang_vel_b),
        "dof_torques_l2": dof_torques_l2(joint_torque_nm),
        "dof_acc_l2": dof_acc_l2(joint_acc_rad_s2),
        "action_rate_l2": action_rate_l2(action, last_action),
        "feet_air_time": feet_air_time(first_contact, last_air_time_s, command),
        "undesired_contacts": undesired_contacts(thigh_contacts, base_lin_vel_b),
    }
    if "feet_slide" in active:
        raw["feet_slide"] = feet_slide(foot_contact_slip_m_s)
    if "feet_slide_grip" in active:
        raw["feet_slide_grip"] = feet_slide_grip(foot_contact_slip_m_s, ground_friction)
    if "base_height_l2" in active:
        raw["base_height_l2"] = base_height_l2(base_height_m, base_height_target_m)
    if "feet_held_up" in active:
        raw["feet_held_up"] = feet_held_up(air_time_s)
    if "feet_stance_balance" in active:
        raw["feet_stance_balance"] = feet_stance_balance(stance_share)
    return {name: active[name] * value * dt_s for name, value in raw.items()}
