"""What a robot world reads out, defined once for both physics backends.

`BatchWorld` (C MuJoCo, live views into mujoco.batch) and `WarpWorld` (MJWarp: host copies of
the device arrays, or with `arrays="torch"` zero-copy torch views of them on the device) hold
(N, ...) arrays `_qpos`, `_qvel`, `_sensordata` and `_cvel` of the same model; every reading
below is one vectorized expression over them, written once for numpy and torch
(`anymal_sim.array_namespace`), so the backends cannot drift apart in what "base linear
velocity" or "foot slip" means.
"""

from __future__ import annotations

import mujoco
import numpy as np

from anymal_sim import constants
from anymal_sim.array_namespace import Array, array_namespace, copy


def _quat_to_rotmat(q_wxyz: Array) -> Array:
    """(N, 4) unit quaternions (w, x, y, z) -> (N, 3, 3) rotation matrices (body -> world)."""
    xp = array_namespace(q_wxyz)
    w, x, y, z = q_wxyz[:, 0], q_wxyz[:, 1], q_wxyz[:, 2], q_wxyz[:, 3]
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ]  # fmt: skip
    return xp.stack(rows, axis=1).reshape(q_wxyz.shape[0], 3, 3)


def yaw_from_quat(q_wxyz: Array) -> Array:
    """Heading (rad) of (N, 4) base quaternions."""
    xp = array_namespace(q_wxyz)
    w, x, y, z = q_wxyz[:, 0], q_wxyz[:, 1], q_wxyz[:, 2], q_wxyz[:, 3]
    return xp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def contact_point_slip_xy(v_centre_w: Array, omega_w: Array, radius_m: float) -> Array:
    """(..., 2) world xy velocity of the lowest point of a sphere (its contact on flat ground).

    v_contact = v_centre + omega x (p_contact - p_centre), p_contact - p_centre = (0, 0, -r):
    a sphere rolling without slipping (v_centre = omega x (0, 0, r)) reads 0.
    """
    xp = array_namespace(v_centre_w, omega_w)
    v, w = v_centre_w, omega_w
    if xp is np:
        v, w = np.asarray(v), np.asarray(w)
    # omega x (0, 0, -r) = (-r * wy, r * wx, 0)
    return xp.stack([v[..., 0] - radius_m * w[..., 1], v[..., 1] + radius_m * w[..., 0]], -1)


def _norm_last(x: Array) -> Array:
    """Euclidean norm over the last axis (numpy's and torch's `linalg.norm` differ in name)."""
    return array_namespace(x).sqrt((x * x).sum(-1))


# Above this |qvel| (rad/s or m/s, any DoF) a world counts as diverged: 130x the 7.5 rad/s joint
# speed limit, far beyond what a tumbling robot reaches.
MAX_PLAUSIBLE_SPEED = 1000.0


class WorldReadings:
    """Readings of N worlds of the ANYmal C model; subclasses provide the state arrays."""

    model: mujoco.MjModel
    num_envs: int
    _qpos: Array  # (N, nq)
    _qvel: Array  # (N, nv)
    _sensordata: Array  # (N, nsensordata)
    _cvel: Array  # (N, nbody, 6): angular (world), then linear
    _diverged: Array  # (N,) bool

    @property
    def _xp(self):  # noqa: ANN202 - numpy or torch, after the state arrays
        return array_namespace(self._qpos)

    def _index_model(self, m: mujoco.MjModel) -> None:
        """Addresses of joints, sensors, feet and the ground in the model (once, at init)."""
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
        self._rotation: Array | None = None  # cached per state, cleared by step/reset
        self._diverged = np.zeros(self.num_envs, dtype=bool)

    def _check_divergence(self) -> None:
        """Mark worlds whose state is not finite or runs away (after each step).

        A world can run away without tripping MuJoCo's own check (|qacc| < 1e10): one PPO run
        logged a joint at ~1e6 rad/s one step before MuJoCo reset it, and that step's
        acceleration penalty alone was -7e8. No ANYmal DoF moves at 1000 rad/s or m/s.
        """
        xp = self._xp
        self._diverged |= ~xp.all(xp.isfinite(self._qpos), axis=1)
        self._diverged |= ~xp.all(xp.abs(self._qvel) < MAX_PLAUSIBLE_SPEED, axis=1)

    def diverged(self) -> Array:
        """(N,) bool: worlds that went unstable since their last reset (the env resets them)."""
        return copy(self._diverged)

    def _sensor(self, name: str) -> Array:
        return self._sensordata[:, self._sensor_slices[name]]

    # ----------------------------------------------------------------------------- readings
    # Kinematic readings come from the current state (exact); force/IMU readings are MuJoCo
    # sensors evaluated during the last physics step (5 ms old, like a real sensor sample).
    @property
    def joint_pos_rad(self) -> Array:
        return self._qpos[:, self._joint_qpos]

    @property
    def joint_vel_rad_s(self) -> Array:
        return self._qvel[:, self._joint_qvel]

    @property
    def joint_torque_nm(self) -> Array:
        """Torque the actuators applied during the last physics step."""
        taus = [self._sensor(f"tau_{n}") for n in constants.JOINT_NAMES]
        return self._xp.concatenate(taus, axis=1)

    @property
    def base_pos_w(self) -> Array:
        return copy(self._qpos[:, 0:3])

    @property
    def base_quat_wxyz(self) -> Array:
        q = self._qpos[:, 3:7]
        return q / _norm_last(q)[:, None]

    def base_rotation(self) -> Array:
        """(N, 3, 3) base-to-world rotation (computed once per state)."""
        if self._rotation is None:
            self._rotation = _quat_to_rotmat(self.base_quat_wxyz)
        return self._rotation

    @property
    def base_lin_vel_b(self) -> Array:
        """Base linear velocity in the base frame (m/s)."""
        return self._xp.einsum("nji,nj->ni", self.base_rotation(), self._qvel[:, 0:3])

    @property
    def base_lin_vel_w(self) -> Array:
        return copy(self._qvel[:, 0:3])

    @property
    def base_ang_vel_b(self) -> Array:
        """Base angular velocity in the base frame (rad/s); MuJoCo's free joint stores it so."""
        return copy(self._qvel[:, 3:6])

    @property
    def projected_gravity_b(self) -> Array:
        """Unit gravity direction expressed in the base frame ((0, 0, -1) when level)."""
        return -self.base_rotation()[:, 2, :]

    @property
    def imu_lin_acc_b(self) -> Array:
        """Accelerometer (m/s^2): proper acceleration, i.e. +9.81 on z when at rest and level."""
        return copy(self._sensor("imu_acc"))

    @property
    def imu_ang_vel_b(self) -> Array:
        return copy(self._sensor("imu_gyro"))

    @property
    def imu_quat_wxyz(self) -> Array:
        return copy(self._sensor("imu_quat"))

    @property
    def base_height_m(self) -> Array:
        """Base height above the world z = 0 plane (terrain height is subtracted by callers)."""
        return copy(self._qpos[:, 2])

    @property
    def foot_contact_force_n(self) -> Array:
        """(N, 4) normal contact force on each foot (LF, RF, LH, RH)."""
        forces = [self._sensor(f"force_{f}") for f in constants.FOOT_NAMES]
        return self._xp.concatenate(forces, axis=1)

    @property
    def foot_vel_w(self) -> Array:
        """(N, 4, 3) world-frame linear velocity of each foot centre."""
        return self._xp.stack([self._sensor(f"vel_{f}") for f in constants.FOOT_NAMES], axis=1)

    @property
    def foot_slip_vel_m_s(self) -> Array:
        """(N, 4) tangential (xy) speed of each foot while it touches the ground, else 0."""
        speed = _norm_last(self.foot_vel_w[:, :, 0:2])
        return self._xp.where(
            self.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N, speed, 0.0
        )

    @property
    def foot_contact_slip_vel_m_s(self) -> Array:
        """(N, 4) xy speed of each foot's contact point while it touches the ground, else 0.

        Unlike `foot_slip_vel_m_s` (the foot centre's speed, which counts a foot rolling with
        its shank as slip), this is v_centre + omega_shank x (p_contact - p_centre) with the
        contact point r below the centre: exact on flat ground, approximate on slopes.
        """
        omega = self._cvel[:, self._foot_bodies, 0:3]
        slip = contact_point_slip_xy(self.foot_vel_w, omega, self._foot_radius_m)
        speed = _norm_last(slip)
        return self._xp.where(
            self.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N, speed, 0.0
        )

    @property
    def base_contact(self) -> Array:
        """(N,) bool: the base touches the ground (termination)."""
        return self._sensor("contact_base")[:, 0] > 0

    @property
    def thigh_contacts(self) -> Array:
        """(N, 4) bool: each thigh touches the ground (undesired contact)."""
        contacts = [self._sensor(f"contact_{t}") for t in constants.THIGH_NAMES]
        return self._xp.concatenate(contacts, axis=1) > 0

    @property
    def illegal_contact(self) -> Array:
        """(N,) bool: base or any thigh touches the ground."""
        return self.base_contact | self._xp.any(self.thigh_contacts, axis=1)
