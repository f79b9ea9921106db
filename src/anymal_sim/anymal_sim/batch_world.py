"""N independent ANYmal C worlds stepped by MuJoCo's C++ thread pool (mujoco.batch).

This is the one physics path of the project: the training env steps it with N = num_envs and
the simulator node with N = 1. There is no per-env Python loop on the hot path: controls are
written into one (N, 12) view, `step` advances all worlds in C++, and every reading
(anymal_sim.world_readings) is a vectorized numpy expression over views of the batch's state.
"""

from __future__ import annotations

import os

import mujoco
import mujoco.batch
import numpy as np

from anymal_sim import constants
from anymal_sim.model import HeightField, SolverConfig, build_model, set_actuator_mode
from anymal_sim.world_readings import WorldReadings


class BatchWorld(WorldReadings):
    """Physics of `num_envs` ANYmal C robots; readings are (num_envs, ...) numpy arrays.

    Args:
        num_envs: number of independent worlds.
        nthread: C++ worker threads (default: all cores).
        solver: MuJoCo solver settings.
        terrain: optional height field shared by all worlds (flat plane if None).

    """

    def __init__(
        self,
        num_envs: int,
        nthread: int | None = None,
        solver: SolverConfig | None = None,
        terrain: HeightField | None = None,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = num_envs
        self.model = build_model(solver, terrain)
        self.terrain = terrain
        nthread = os.cpu_count() or 1 if nthread is None else nthread
        # One thread gains nothing from a pool; tiny batches run on the calling thread.
        self._batch = mujoco.batch.Batch(
            self.model, num_envs, nthread=nthread if num_envs > 1 else 0, persistent=True
        )
        self.nthread = self._batch.nthread
        m = self.model
        self._qpos = self._batch.bind("qpos")
        self._qvel = self._batch.bind("qvel")
        self._ctrl = self._batch.bind("ctrl")
        self._time = self._batch.bind("time")
        self._sensordata = self._batch.bind("sensordata")
        self._cvel = self._batch.bind("cvel")  # (N, nbody, 6): angular (world), then linear
        self._friction = self._batch.expand("geom_friction")
        # The batch holds its own copy of the model: per-world parameters go through expand().
        self._gainprm = self._batch.expand("actuator_gainprm")
        self._biasprm = self._batch.expand("actuator_biasprm")
        self._index_model(m)
        self.pd_gains: tuple[float, float] | None = None
        self.set_torque_mode()
        self.reset(np.arange(num_envs))

    # ----------------------------------------------------------------------------- actuation
    def set_torque_mode(self) -> None:
        """Ctrl = joint torque (N m); used by learned or ground-truth actuator models."""
        set_actuator_mode(self.model, None, None)
        self._gainprm[:] = self.model.actuator_gainprm
        self._biasprm[:] = self.model.actuator_biasprm
        self.pd_gains = None

    def set_pd_mode(self, kp: float, kd: float) -> None:
        """Ctrl = joint target (rad); MuJoCo applies kp*(target-q) - kd*qdot, clipped to +-80."""
        set_actuator_mode(self.model, kp, kd)
        self._gainprm[:] = self.model.actuator_gainprm
        self._biasprm[:] = self.model.actuator_biasprm
        self.pd_gains = (kp, kd)

    def step(self, ctrl: np.ndarray, nstep: int = 1) -> None:
        """Hold `ctrl` (N, 12) for `nstep` physics steps of PHYSICS_DT_S each."""
        ctrl = np.asarray(ctrl, dtype=np.float64)
        if ctrl.shape != (self.num_envs, constants.NUM_JOINTS):
            raise ValueError(f"ctrl must have shape ({self.num_envs}, 12), got {ctrl.shape}")
        if not np.all(np.isfinite(ctrl)):
            raise ValueError("ctrl contains NaN or Inf")
        self._ctrl[:] = ctrl
        expected_time = self._time + nstep * self.model.opt.timestep
        self._batch.step(nstep=nstep)
        self._rotation = None
        # MuJoCo resets a world whose accelerations blow up (and warns); its clock restarts.
        self._diverged |= self._time < expected_time - 1e-9
        self._check_divergence()

    # ----------------------------------------------------------------------------- state I/O
    def reset(
        self,
        env_ids: np.ndarray,
        base_pos: np.ndarray | None = None,
        base_quat_wxyz: np.ndarray | None = None,
        base_lin_vel_w: np.ndarray | None = None,
        base_ang_vel_b: np.ndarray | None = None,
        joint_pos_rad: np.ndarray | None = None,
    ) -> None:
        """Place robots `env_ids`; unspecified parts default to the standing pose at rest."""
        ids = np.asarray(env_ids, dtype=np.int64)
        if ids.size == 0:
            return
        n = ids.size
        self._batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos = np.zeros((n, self.model.nq))
        qvel = np.zeros((n, self.model.nv))
        qpos[:, 0:3] = (0.0, 0.0, constants.SPAWN_HEIGHT_M) if base_pos is None else base_pos
        qpos[:, 3:7] = (1.0, 0.0, 0.0, 0.0) if base_quat_wxyz is None else base_quat_wxyz
        qpos[:, self._joint_qpos] = (
            constants.DEFAULT_JOINT_POS_RAD if joint_pos_rad is None else joint_pos_rad
        )
        if base_lin_vel_w is not None:
            qvel[:, 0:3] = base_lin_vel_w
        if base_ang_vel_b is not None:
            qvel[:, 3:6] = base_ang_vel_b
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        self._ctrl[ids] = 0.0
        self._diverged[ids] = False
        self._batch.forward(ids)
        self._rotation = None

    def set_ground_friction(self, env_ids: np.ndarray, mu: np.ndarray | float) -> None:
        """Set the ground's Coulomb coefficient in worlds `env_ids` (it has contact priority)."""
        mu = np.broadcast_to(np.asarray(mu, dtype=np.float64), (np.size(env_ids),))
        if not np.all(np.isfinite(mu)) or np.any(mu < 0):
            raise ValueError(f"friction coefficients must be finite and >= 0, got {mu}")
        self._friction[np.asarray(env_ids), self._ground_geom, 0] = mu

    def ground_friction(self) -> np.ndarray:
        """(N,) current ground friction coefficient per world."""
        return self._friction[:, self._ground_geom, 0].copy()

    @property
    def time_s(self) -> np.ndarray:
        return self._time.copy()

    def add_base_velocity_w(self, env_ids: np.ndarray, delta_m_s: np.ndarray) -> None:
        """Add a world-frame linear velocity kick (a push) to the bases of `env_ids`."""
        ids = np.asarray(env_ids, dtype=np.int64)
        if ids.size:
            self._qvel[ids, 0:3] += delta_m_s
