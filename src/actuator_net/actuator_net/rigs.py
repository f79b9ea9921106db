"""Test rigs for logging actuator data: the robot hung in the air, and the robot on the ground.

Both expose the same small interface (`joint_pos_rad`, `joint_vel_rad_s`, `step(torques_nm)`,
`fallen()`, `reset(ids)`) so the data generator treats them alike. Both run the project's one
MJCF through `anymal_sim.model.build_spec`, in torque mode, at PHYSICS_DT_S.

In-air rig: PACE-style identification data come from a robot whose base is fixed in the air. We
remove the base's free joint from the spec and hang the base 1 m above the ground, so the legs
swing freely under gravity and never touch the ground. (Resetting a free base every step would
inject fake impulses; a welded base is the honest equivalent of the real test stand.)
"""

from __future__ import annotations

import mujoco
import mujoco.batch
import numpy as np

from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld
from anymal_sim.model import build_spec, set_actuator_mode

HANG_HEIGHT_M: float = 1.0
# A ground robot whose base sinks below this (or touches the ground) is reset.
FALLEN_BASE_HEIGHT_M: float = 0.25


class FixedBaseRig:
    """`num_envs` robots with the base welded in the air (no free joint)."""

    def __init__(self, num_envs: int, nthread: int = 0) -> None:
        spec = build_spec()
        base = spec.body(constants.BASE_BODY)
        for joint in list(base.joints):
            spec.delete(joint)
        base.pos = [0.0, 0.0, HANG_HEIGHT_M]
        self.model = spec.compile()
        set_actuator_mode(self.model, None, None)
        m = self.model
        if [m.actuator(n).id for n in constants.JOINT_NAMES] != list(range(constants.NUM_JOINTS)):
            raise RuntimeError("MJCF actuator order differs from constants.JOINT_NAMES")
        self.num_envs = num_envs
        self._batch = mujoco.batch.Batch(m, num_envs, nthread=nthread if num_envs > 1 else 0)
        self._qpos = self._batch.bind("qpos")
        self._qvel = self._batch.bind("qvel")
        self._ctrl = self._batch.bind("ctrl")
        self._jq = np.array([m.jnt_qposadr[m.joint(n).id] for n in constants.JOINT_NAMES])
        self._jv = np.array([m.jnt_dofadr[m.joint(n).id] for n in constants.JOINT_NAMES])
        self.reset(np.arange(num_envs))

    @property
    def joint_pos_rad(self) -> np.ndarray:
        return self._qpos[:, self._jq].copy()

    @property
    def joint_vel_rad_s(self) -> np.ndarray:
        return self._qvel[:, self._jv].copy()

    def step(self, torques_nm: np.ndarray) -> None:
        self._ctrl[:] = torques_nm
        self._batch.step()

    def fallen(self) -> np.ndarray:
        """A hung robot cannot fall; only divergence ends its episode."""
        return ~np.isfinite(self._qvel).all(axis=1)

    def reset(self, env_ids: np.ndarray) -> None:
        ids = np.asarray(env_ids, dtype=np.int64)
        if ids.size == 0:
            return
        self._batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos = self._qpos[ids]
        qpos[:, self._jq] = constants.DEFAULT_JOINT_POS_RAD
        self._qpos[ids] = qpos
        self._qvel[ids] = 0.0
        self._ctrl[ids] = 0.0
        self._batch.forward(ids)


class GroundRig:
    """`num_envs` free-base robots standing on flat ground (the project's BatchWorld)."""

    def __init__(self, num_envs: int, nthread: int | None = None) -> None:
        self.num_envs = num_envs
        self.world = BatchWorld(num_envs, nthread=nthread)
        self.world.set_torque_mode()

    @property
    def joint_pos_rad(self) -> np.ndarray:
        return self.world.joint_pos_rad.copy()

    @property
    def joint_vel_rad_s(self) -> np.ndarray:
        return self.world.joint_vel_rad_s.copy()

    def step(self, torques_nm: np.ndarray) -> None:
        self.world.step(torques_nm, nstep=1)

    def fallen(self) -> np.ndarray:
        w = self.world
        return w.diverged() | w.base_contact | (w.base_height_m < FALLEN_BASE_HEIGHT_M)

    def reset(self, env_ids: np.ndarray) -> None:
        self.world.reset(np.asarray(env_ids, dtype=np.int64))
