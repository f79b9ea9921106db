"""The simulator's ROS-free core: one robot's world, its friction schedule, resets, safe torque.

The node (`anymal_sim.node`) owns the ROS side (parameters, topics, timers, the lockstep
handshake) and calls these in the order the training env does: friction on a policy boundary,
one physics step, the fall/reset check on the next boundary.
"""

from __future__ import annotations

import numpy as np

from anymal_ros.cdr import JointStateView
from anymal_ros.input_validation import InputError, JointNameMap, check_vector
from anymal_sim import constants, lockstep
from anymal_sim.batch_world import BatchWorld
from anymal_sim.pd import pd_torque
from anymal_sim.randomize import ResetRandomization, sample_reset_state
from anymal_sim.terrain_file import load_terrain

Friction = tuple[float, float, float]  # static, dynamic, MuJoCo mu


def parse_friction(data: object) -> tuple[Friction, float]:
    """A /friction message's data -> ((static, dynamic, mu), effective time in s).

    `[static, dynamic, mu]` (no effective time: from now) or `[..., effective_time_s]`.

    Raises:
        InputError: wrong size, non-finite, negative or > 10 coefficients.

    """
    values = np.asarray(data, dtype=np.float64)
    if values.size == 3:  # no effective time: from now
        values = np.append(values, 0.0)
    check_vector(values, 4, 1e6, "friction")
    static, dynamic, mu, eff_s = (float(v) for v in values)
    if min(static, dynamic, mu, eff_s) < 0 or max(static, dynamic, mu) > 10:
        raise InputError(f"friction values {values[:3]} outside [0, 10]", "range")
    return (static, dynamic, mu), eff_s


def parse_torques(view: JointStateView, names: JointNameMap, absurd_nm: float) -> np.ndarray:
    """/joint_torques effort in JOINT_NAMES order, clipped to +-TORQUE_LIMIT_NM.

    Raises:
        InputError: unknown/missing joint names, wrong size, non-finite or beyond `absurd_nm`.

    """
    perm = names.permutation(view.names)
    tau = check_vector(view.effort, constants.NUM_JOINTS, absurd_nm, "effort")
    return np.clip(names.reorder(tau, perm), -constants.TORQUE_LIMIT_NM, constants.TORQUE_LIMIT_NM)


def step_timing_stats(wait_ms: np.ndarray, work_ms: np.ndarray) -> dict[str, float]:
    """p50/p99 of the per-step waits (plain steps, policy ticks) and of the sim's own work.

    Both arrays are indexed by step (ring slot = step modulo a multiple of DECIMATION).
    """
    n = min(wait_ms.size, work_ms.size)
    if n < 8:
        return {}
    tick = (np.arange(n) % constants.DECIMATION) == 0
    out = {}
    for name, values in (
        ("wait_plain", wait_ms[:n][~tick]),
        ("wait_tick", wait_ms[:n][tick]),
        ("sim_work", work_ms[:n]),
    ):
        out[f"{name}_p50"] = float(np.percentile(values, 50))
        out[f"{name}_p99"] = float(np.percentile(values, 99))
    return out


class SimCore:
    """One robot (BatchWorld, N = 1) on flat ground or the height field of `terrain_file`.

    Args:
        terrain_file: '' (flat) or a file written by `terrain_manager.terrain_file`.
        seed: reset randomization seed.
        reset_randomization: randomize resets like training (else the default pose).
        initial_friction: ground coefficient until a friction change applies.

    Raises:
        OSError, ValueError: an unreadable terrain file.

    """

    def __init__(
        self,
        terrain_file: str = "",
        seed: int = 0,
        reset_randomization: bool = False,
        initial_friction: float = 1.0,
    ) -> None:
        self.rng = np.random.default_rng(seed)
        self.spawn_origin_w = np.zeros(3)
        field = None
        if terrain_file:
            field, self.spawn_origin_w = load_terrain(terrain_file)
        self.reset_randomization = reset_randomization
        self.world = BatchWorld(1, nthread=0, terrain=field)
        self.world.set_torque_mode()
        self.reset_world()
        self.world.set_ground_friction([0], initial_friction)
        self.friction: Friction = (initial_friction, initial_friction, initial_friction)
        self.friction_queue: lockstep.StampedQueue[Friction] = lockstep.StampedQueue()
        self.step = 0

    @property
    def stamp_ns(self) -> int:
        """Sim time of the current step (integer ns)."""
        return lockstep.step_stamp_ns(self.step)

    def reset_world(self) -> None:
        cfg = ResetRandomization() if self.reset_randomization else None
        state = sample_reset_state(self.rng, 1, cfg)
        state["base_pos"] = state["base_pos"] + self.spawn_origin_w
        self.world.reset(np.array([0]), **state)

    def safe_torques(self, kind: str) -> np.ndarray:
        """'zero', or 'hold': the training PD toward the default pose, from the exact state."""
        if kind == "zero":
            return np.zeros(constants.NUM_JOINTS)
        w = self.world
        return pd_torque(constants.DEFAULT_JOINT_POS_RAD, w.joint_pos_rad[0], w.joint_vel_rad_s[0])

    def apply_due_friction(self) -> bool:
        """Apply the friction change due now, if any; True if the coefficient changed."""
        now = self.stamp_ns
        if not self.friction_queue.due(now):
            return False
        value = self.friction_queue.value_at(now)
        if value is None or value == self.friction:  # counted as applied all the same
            return False
        self.friction = value
        self.world.set_ground_friction([0], value[2])
        return True

    def physics_step(self, tau: np.ndarray) -> None:
        """Apply `tau` (12,) for one 5 ms step."""
        self.world.step(tau[None], nstep=1)
        self.step += 1

    def reset_if_needed(self, requested: str | None, auto_reset_on_fall: bool) -> str | None:
        """Reset on divergence, a fall (base contact) or a request; return the reason or None."""
        w = self.world
        reason = requested
        if w.diverged()[0]:
            reason = "diverged"
        elif auto_reset_on_fall and w.base_contact[0]:
            reason = "fall"
        if reason is not None:
            self.reset_world()
        return reason
