"""N independent ANYmal C worlds stepped by MuJoCo's C++ thread pool (mujoco.batch).

This is the one physics path of the project: the training env steps it with N = num_envs and
the simulator node with N = 1. There is no per-env Python loop on the hot path: controls are
written into one (N, 12) view, `step` advances all worlds in C++, and every reading below is a
vectorized numpy expression over (N, ...) arrays.
"""

from __future__ import annotations

import os

import mujoco
import mujoco.batch
import numpy as np

from anymal_sim import constants
from anymal_sim.model import HeightField, SolverConfig, build_model, set_actuator_mode


def _quat_to_rotmat(q_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (w, x, y, z) -> (N, 3, 3) rotation matrices (body -> world)."""
    w, x, y, z = q_wxyz[:, 0], q_wxyz[:, 1], q_wxyz[:, 2], q_wxyz[:, 3]
    r = np.empty((q_wxyz.shape[0], 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - w * z)
    r[:, 0, 2] = 2 * (x * z + w * y)
    r[:, 1, 0] = 2 * (x * y + w * z)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - w * x)
    r[:, 2, 0] = 2 * (x * z - w * y)
    r[:, 2, 1] = 2 * (y * z + w * x)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def yaw_from_quat(q_wxyz: np.ndarray) -> np.ndarray:
    """Heading (rad) of (N, 4) base quaternions."""
    w, x, y, z = q_wxyz[:, 0], q_wxyz[:, 1], q_wxyz[:, 2], q_wxyz[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def contact_point_slip_xy(
    v_centre_w: np.ndarray, omega_w: np.ndarray, radius_m: float
) -> np.ndarray:
    """(..., 2) world xy velocity of the lowest point of a sphere (its contact on flat ground).

    v_contact = v_centre + omega x (p_contact - p_centre), p_contact - p_centre = (0, 0, -r):
    a sphere rolling without slipping (v_centre = omega x (0, 0, r)) reads 0.
    """
    v, w = np.asarray(v_centre_w), np.asarray(omega_w)
    # omega x (0, 0, -r) = (-r * wy, r * wx, 0)
    return np.stack([v[..., 0] - radius_m * w[..., 1], v[..., 1] + radius_m * w[..., 0]], -1)


# Above this |qvel| (rad/s or m/s, any DoF) a world counts as diverged: 130x the 7.5 rad/s joint
# speed limit, far beyond what a tumbling robot reaches.
MAX_PLAUSIBLE_SPEED = 1000.0


class BatchWorld:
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
        self._ground_geom = m.geom(constants.GROUND_GEOM).id
        self._foot_bodies = np.array([m.geom_bodyid[m.geom(f).id] for f in constants.FOOT_NAMES])
        self._foot_radius_m = float(m.geom(constants.FOOT_NAMES[0]).size[0])
        self._sensor_slices = {
            m.sensor(i).name: slice(int(m.sensor_adr[i]), int(m.sensor_adr[i] + m.sensor_dim[i]))
            for i in range(m.nsensor)
        }
        self._joint_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in constants.JOINT_NAMES])
        self._joint_qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in constants.JOINT_NAMES])
        actuator_ids = [m.actuator(n).id for n in constants.JOINT_NAMES]
        if actuator_ids != list(range(constants.NUM_JOINTS)):
            raise RuntimeError("MJCF actuator order differs from constants.JOINT_NAMES")
        self.pd_gains: tuple[float, float] | None = None
        self._diverged = np.zeros(num_envs, dtype=bool)
        self._rotation: np.ndarray | None = None  # cached per state, cleared by step/reset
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
        self._diverged |= ~np.isfinite(self._qpos).all(axis=1)
        # A world can also run away without tripping MuJoCo's check (|qacc| < 1e10): one PPO run
        # logged a joint at ~1e6 rad/s one step before MuJoCo reset it, and that step's
        # acceleration penalty alone was -7e8. No ANYmal DoF moves at 1000 rad/s or m/s.
        self._diverged |= ~(np.abs(self._qvel) < MAX_PLAUSIBLE_SPEED).all(axis=1)

    def diverged(self) -> np.ndarray:
        """(N,) bool: worlds that went unstable since their last reset (the env resets them)."""
        return self._diverged.copy()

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

    def _sensor(self, name: str) -> np.ndarray:
        return self._sensordata[:, self._sensor_slices[name]]

    # ----------------------------------------------------------------------------- readings
    # Kinematic readings come from the current state (exact); force/IMU readings are MuJoCo
    # sensors evaluated during the last physics step (5 ms old, like a real sensor sample).
    @property
    def joint_pos_rad(self) -> np.ndarray:
        return self._qpos[:, self._joint_qpos]

    @property
    def joint_vel_rad_s(self) -> np.ndarray:
        return self._qvel[:, self._joint_qvel]

    @property
    def joint_torque_nm(self) -> np.ndarray:
        """Torque the actuators applied during the last physics step."""
        return np.concatenate([self._sensor(f"tau_{n}") for n in constants.JOINT_NAMES], axis=1)

    @property
    def base_pos_w(self) -> np.ndarray:
        return self._qpos[:, 0:3].copy()

    @property
    def base_quat_wxyz(self) -> np.ndarray:
        q = self._qpos[:, 3:7]
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    def base_rotation(self) -> np.ndarray:
        """(N, 3, 3) base-to-world rotation (computed once per state)."""
        if self._rotation is None:
            self._rotation = _quat_to_rotmat(self.base_quat_wxyz)
        return self._rotation

    @property
    def base_lin_vel_b(self) -> np.ndarray:
        """Base linear velocity in the base frame (m/s)."""
        return np.einsum("nji,nj->ni", self.base_rotation(), self._qvel[:, 0:3])

    @property
    def base_lin_vel_w(self) -> np.ndarray:
        return self._qvel[:, 0:3].copy()

    @property
    def base_ang_vel_b(self) -> np.ndarray:
        """Base angular velocity in the base frame (rad/s); MuJoCo's free joint stores it so."""
        return self._qvel[:, 3:6].copy()

    @property
    def projected_gravity_b(self) -> np.ndarray:
        """Unit gravity direction expressed in the base frame ((0, 0, -1) when level)."""
        return -self.base_rotation()[:, 2, :]

    @property
    def imu_lin_acc_b(self) -> np.ndarray:
        """Accelerometer (m/s^2): proper acceleration, i.e. +9.81 on z when at rest and level."""
        return self._sensor("imu_acc").copy()

    @property
    def imu_ang_vel_b(self) -> np.ndarray:
        return self._sensor("imu_gyro").copy()

    @property
    def imu_quat_wxyz(self) -> np.ndarray:
        return self._sensor("imu_quat").copy()

    @property
    def base_height_m(self) -> np.ndarray:
        """Base height above the world z = 0 plane (terrain height is subtracted by callers)."""
        return self._qpos[:, 2].copy()

    @property
    def foot_contact_force_n(self) -> np.ndarray:
        """(N, 4) normal contact force on each foot (LF, RF, LH, RH)."""
        return np.concatenate([self._sensor(f"force_{f}") for f in constants.FOOT_NAMES], axis=1)

    @property
    def foot_vel_w(self) -> np.ndarray:
        """(N, 4, 3) world-frame linear velocity of each foot centre."""
        return np.stack([self._sensor(f"vel_{f}") for f in constants.FOOT_NAMES], axis=1)

    @property
    def foot_slip_vel_m_s(self) -> np.ndarray:
        """(N, 4) tangential (xy) speed of each foot while it touches the ground, else 0."""
        speed = np.linalg.norm(self.foot_vel_w[:, :, 0:2], axis=2)
        return np.where(
            self.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N, speed, 0.0
        )

    @property
    def foot_contact_slip_vel_m_s(self) -> np.ndarray:
        """(N, 4) xy speed of each foot's contact point while it touches the ground, else 0.

        Unlike `foot_slip_vel_m_s` (the foot centre's speed, which counts a foot rolling with
        its shank as slip), this is v_centre + omega_shank x (p_contact - p_centre) with the
        contact point r below the centre: exact on flat ground, approximate on slopes.
        """
        omega = self._cvel[:, self._foot_bodies, 0:3]
        slip = contact_point_slip_xy(self.foot_vel_w, omega, self._foot_radius_m)
        speed = np.linalg.norm(slip, axis=2)
        return np.where(
            self.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N, speed, 0.0
        )

    @property
    def base_contact(self) -> np.ndarray:
        """(N,) bool: the base touches the ground (termination)."""
        return self._sensor("contact_base")[:, 0] > 0

    @property
    def thigh_contacts(self) -> np.ndarray:
        """(N, 4) bool: each thigh touches the ground (undesired contact)."""
        return (
            np.concatenate([self._sensor(f"contact_{t}") for t in constants.THIGH_NAMES], axis=1)
            > 0
        )

    @property
    def illegal_contact(self) -> np.ndarray:
        """(N,) bool: base or any thigh touches the ground."""
        return self.base_contact | self.thigh_contacts.any(axis=1)

    def add_base_velocity_w(self, env_ids: np.ndarray, delta_m_s: np.ndarray) -> None:
        """Add a world-frame linear velocity kick (a push) to the bases of `env_ids`."""
        ids = np.asarray(env_ids, dtype=np.int64)
        if ids.size:
            self._qvel[ids, 0:3] += delta_m_s
