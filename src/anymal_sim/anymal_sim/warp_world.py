"""The same N-robot physics on MuJoCo Warp (MJWarp): the GPU backend's world (issue 40, step 1).

`WarpWorld` compiles the project's own MJCF (`model.build_model`, the CPU path's solver
settings) and keeps N worlds on a Warp device: "cuda" on a GPU machine, "cpu" for tests (Warp's
CPU device compiles the kernels once, ~1 min on 2 cores, cached in ~/.cache/warp, then runs
~3-4 k physics steps/s for a few worlds: a test device, not a training one). The ground
friction is a batched model field, one value per world, as `BatchWorld.set_ground_friction`.

The interface is `BatchWorld`'s, so `LocomotionEnv` runs on either (`EnvConfig.backend`): torque
or PD control, resets with velocities, pushes, per-world friction, divergence, and every reading
of `anymal_sim.world_readings`. Two ways to read the state (qpos, qvel, sensordata, cvel):

- `arrays="numpy"`: copied to the host after each step and read with numpy (float64), one
  device-to-host round trip per physics step; the env then runs exactly the CPU path's code.
- `arrays="torch"`: zero-copy torch views of the device arrays (float32, `warp.to_torch`); the
  same reading formulas run as torch ops on the device, and resets, pushes and friction write
  into the views. Nothing of the state crosses to the host (the device-resident env).

Needs the optional extra `.[gpu]` (mujoco-warp 4.0.0 with mujoco 4.0.1: a bare mujoco-warp pulls
a newer mujoco whose model it cannot read).
"""

from __future__ import annotations

import numpy as np

from anymal_sim import constants
from anymal_sim.array_namespace import Array, copy, is_torch, like, to_numpy
from anymal_sim.model import HeightField, SolverConfig, build_model, set_actuator_mode
from anymal_sim.world_readings import WorldReadings

# Per world: a fallen robot touches the ground with base, thighs, shanks and feet (~14 contacts);
# the elliptic cone gives 3 constraint rows a contact, plus joint limits.
NCONMAX_PER_WORLD = 24
NJMAX_PER_WORLD = 128
ARRAYS = ("numpy", "torch")


class WarpUnavailableError(RuntimeError):
    """The Warp backend cannot run here (extra not installed, or no such device)."""


def _import_warp():  # noqa: ANN202 - returns the two modules
    try:
        import warp as wp

        wp.config.quiet = True  # no banner, no per-kernel "module load" lines (log_level
        if hasattr(wp, "LOG_WARNING"):  # from warp-lang 1.20 on)
            wp.config.log_level = wp.LOG_WARNING
        import mujoco_warp as mjw
    except ImportError as exc:
        raise WarpUnavailableError(
            f"the Warp backend needs the gpu extra (pip install -e '.[gpu]'): {exc}"
        ) from exc
    return wp, mjw


def check_device(device: str) -> str:
    """`device` if Warp can run on it, else WarpUnavailableError ("cuda" without a GPU)."""
    wp, _ = _import_warp()
    wp.init()
    if device.startswith("cuda") and wp.get_cuda_device_count() == 0:
        raise WarpUnavailableError(
            f"device {device!r} asked for, but Warp finds no CUDA device on this machine "
            "(use --device cpu, or run on a machine with an NVIDIA GPU and driver)"
        )
    if device != "cpu" and not device.startswith("cuda"):
        raise WarpUnavailableError(f"unknown Warp device {device!r}; expected cpu, cuda or cuda:N")
    return device


class WarpWorld(WorldReadings):
    """Physics of `num_envs` ANYmal C robots on a Warp device; readings as host numpy arrays
    or as torch tensors on the device (`arrays`).
    """

    def __init__(
        self,
        num_envs: int,
        device: str = "cpu",
        solver: SolverConfig | None = None,
        terrain: HeightField | None = None,
        pd_gains: tuple[float, float] | None = None,
        arrays: str = "numpy",
    ) -> None:
        """`pd_gains` (kp, kd): ctrl is a joint target and MuJoCo's actuators apply the PD law
        (the CPU path's implicit PD, `BatchWorld.set_pd_mode`); None: ctrl is a joint torque.
        """
        import mujoco

        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if arrays not in ARRAYS:
            raise ValueError(f"arrays must be one of {ARRAYS}, got {arrays!r}")
        self.arrays = arrays
        self.device = check_device(device)
        wp, mjw = _import_warp()
        self._wp, self._mjw = wp, mjw
        self.num_envs = num_envs
        self.model = build_model(solver, terrain)
        self.terrain = terrain
        self._index_model(self.model)
        m = self.model
        data = mujoco.MjData(m)
        with wp.ScopedDevice(self.device):
            self._m = mjw.put_model(m, batch_sizes={"geom_friction": num_envs})
            self._d = mjw.put_data(
                m, data, nworld=num_envs,
                nconmax=NCONMAX_PER_WORLD, njmax=NJMAX_PER_WORLD,
            )  # fmt: skip
        # The CPU path runs the same 4 Newton iterations and 6 line-search steps without a word
        # when they do not converge; MJWarp would print a warning every step.
        for kind in ("ITERATIONS", "LS_ITERATIONS"):
            if hasattr(mjw.OverflowType, kind):
                self._m.opt.warn_overflow &= ~getattr(mjw.OverflowType, kind)
        self._friction = np.tile(m.geom_friction.astype(np.float32), (num_envs, 1, 1))
        if arrays == "torch":
            self._bind_torch_views()
        self.pd_gains: tuple[float, float] | None = None
        if pd_gains is None:
            self.set_torque_mode()
        else:
            self.set_pd_mode(*pd_gains)
        self.reset(np.arange(num_envs))

    def _bind_torch_views(self) -> None:
        """State, ctrl and friction as torch views of the Warp arrays (shared memory)."""
        import torch

        wp = self._wp
        self._qpos, self._qvel = wp.to_torch(self._d.qpos), wp.to_torch(self._d.qvel)
        self._sensordata, self._cvel = wp.to_torch(self._d.sensordata), wp.to_torch(self._d.cvel)
        self._ctrl = wp.to_torch(self._d.ctrl)
        self._friction_view = wp.to_torch(self._m.geom_friction)
        dev = self._qpos.device
        for name in ("_joint_qpos", "_joint_qvel", "_foot_bodies"):  # indices live on device
            setattr(self, name, torch.as_tensor(getattr(self, name), device=dev))
        self._diverged = torch.zeros(self.num_envs, dtype=torch.bool, device=dev)

    def _torch_done(self) -> None:
        """Before Warp reads what torch wrote: torch's CUDA stream has finished (no-op on CPU)."""
        if self.arrays == "torch" and self._qpos.is_cuda:
            import torch

            torch.cuda.current_stream(self._qpos.device).synchronize()

    # ----------------------------------------------------------------------------- actuation
    def set_torque_mode(self) -> None:
        """Ctrl = joint torque (N m); used by learned or ground-truth actuator models."""
        self._set_gains(None, None)

    def set_pd_mode(self, kp: float, kd: float) -> None:
        """Ctrl = joint target (rad); MuJoCo applies kp*(target-q) - kd*qdot, clipped to +-80."""
        self._set_gains(kp, kd)

    def _set_gains(self, kp: float | None, kd: float | None) -> None:
        set_actuator_mode(self.model, kp, kd)
        with self._wp.ScopedDevice(self.device):
            for name in ("actuator_gainprm", "actuator_biasprm"):
                field = getattr(self._m, name)
                host = getattr(self.model, name).astype(np.float32)
                shape = tuple(field.shape)  # (1, nu) of vec10 on MJWarp 4.0: add the 10
                if shape[-1] == host.shape[0]:
                    shape += host.shape[1:]
                field.assign(np.broadcast_to(host, shape).copy())
        self.pd_gains = None if kp is None else (kp, kd)

    # ----------------------------------------------------------------------------- stepping
    def step(self, ctrl: Array, nstep: int = 1) -> None:
        """Hold `ctrl` (N, 12: torques in N m, or targets in rad with `pd_gains`) for `nstep`;
        a numpy array, or with `arrays="torch"` also a tensor (then it never leaves the device).
        """
        torch_ctrl = self.arrays == "torch" and is_torch(ctrl)
        tau = ctrl.to(self._ctrl.dtype) if torch_ctrl else np.asarray(ctrl, dtype=np.float32)
        if tuple(tau.shape) != (self.num_envs, constants.NUM_JOINTS):
            raise ValueError(f"ctrl must have shape ({self.num_envs}, 12), got {tuple(tau.shape)}")
        if not bool((tau.isfinite() if torch_ctrl else np.isfinite(tau)).all()):
            raise ValueError("ctrl contains NaN or Inf")
        if self.arrays == "torch":
            self._ctrl.copy_(tau if torch_ctrl else like(tau, self._ctrl))
            self._torch_done()
        with self._wp.ScopedDevice(self.device):
            if self.arrays == "numpy":
                self._d.ctrl.assign(tau)
            for _ in range(nstep):
                self._mjw.step(self._m, self._d)
            self._wp.synchronize_device(self.device)
        self._pull()
        self._check_divergence()

    def _pull(self) -> None:
        """Copy the state the readings use to the host (the one round trip per step); the
        torch views need no copy.
        """
        self._rotation = None
        if self.arrays == "torch":
            return
        self._qpos = self._d.qpos.numpy().astype(np.float64)
        self._qvel = self._d.qvel.numpy().astype(np.float64)
        self._sensordata = self._d.sensordata.numpy().astype(np.float64)
        self._cvel = self._d.cvel.numpy().astype(np.float64)

    # ----------------------------------------------------------------------------- state I/O
    def reset(
        self,
        env_ids: Array,
        base_pos: np.ndarray | None = None,
        base_quat_wxyz: np.ndarray | None = None,
        base_lin_vel_w: np.ndarray | None = None,
        base_ang_vel_b: np.ndarray | None = None,
        joint_pos_rad: np.ndarray | None = None,
    ) -> None:
        """Place robots `env_ids`; unspecified parts default to the standing pose at rest."""
        ids = to_numpy(env_ids).astype(np.int64)
        if ids.size == 0:
            return
        if self.arrays == "torch":  # write into the device state itself
            qpos, qvel, ctrl = self._qpos, self._qvel, self._ctrl
            ids = like(ids, qpos, dtype="int64")
        else:  # edit host copies, then upload them
            qpos, qvel = self._d.qpos.numpy().copy(), self._d.qvel.numpy().copy()
            ctrl = self._d.ctrl.numpy().copy()
        qpos[ids] = 0.0
        qvel[ids] = 0.0
        pos = (0.0, 0.0, constants.SPAWN_HEIGHT_M) if base_pos is None else base_pos
        qpos[ids, 0:3] = like(pos, qpos)
        quat = (1.0, 0.0, 0.0, 0.0) if base_quat_wxyz is None else base_quat_wxyz
        qpos[ids, 3:7] = like(quat, qpos)
        jp = constants.DEFAULT_JOINT_POS_RAD if joint_pos_rad is None else joint_pos_rad
        qpos[ids[:, None], self._joint_qpos[None, :]] = like(jp, qpos)
        if base_lin_vel_w is not None:
            qvel[ids, 0:3] = like(base_lin_vel_w, qvel)
        if base_ang_vel_b is not None:
            qvel[ids, 3:6] = like(base_ang_vel_b, qvel)
        ctrl[ids] = 0.0
        self._torch_done()
        with self._wp.ScopedDevice(self.device):
            if self.arrays == "numpy":
                self._d.qpos.assign(qpos)
                self._d.qvel.assign(qvel)
                self._d.ctrl.assign(ctrl)
            self._mjw.forward(self._m, self._d)
            self._wp.synchronize_device(self.device)
        self._diverged[ids] = False
        self._pull()

    def add_base_velocity_w(self, env_ids: Array, delta_m_s: np.ndarray) -> None:
        """Add a world-frame linear velocity kick (a push) to the bases of `env_ids`."""
        ids = to_numpy(env_ids).astype(np.int64)
        if ids.size == 0:
            return
        if self.arrays == "torch":  # summed in float64 like the host path, so both agree
            at, v = like(ids, self._qvel, dtype="int64"), self._qvel
            v[at, 0:3] = (v[at, 0:3].double() + like(delta_m_s, v, "float64")).to(v.dtype)
            return
        self._qvel[ids, 0:3] += delta_m_s
        with self._wp.ScopedDevice(self.device):
            self._d.qvel.assign(self._qvel.astype(np.float32))

    def set_ground_friction(self, env_ids: Array, mu: np.ndarray | float) -> None:
        """Set the ground's Coulomb coefficient in worlds `env_ids` (a batched model field)."""
        ids = to_numpy(env_ids).astype(np.int64)
        mu = np.broadcast_to(np.asarray(to_numpy(mu), dtype=np.float64), (ids.size,))
        if not np.all(np.isfinite(mu)) or np.any(mu < 0):
            raise ValueError(f"friction coefficients must be finite and >= 0, got {mu}")
        self._friction[ids, self._ground_geom, 0] = mu
        if self.arrays == "torch":
            view = self._friction_view
            view[like(ids, view, dtype="int64"), self._ground_geom, 0] = like(mu, view)
            return
        with self._wp.ScopedDevice(self.device):
            self._m.geom_friction.assign(self._friction)

    def ground_friction(self) -> np.ndarray:
        """(N,) current ground friction coefficient per world."""
        return self._m.geom_friction.numpy()[:, self._ground_geom, 0].astype(np.float64)

    @property
    def time_s(self) -> np.ndarray:
        return self._d.time.numpy().astype(np.float64)

    @property
    def qpos(self) -> Array:
        return copy(self._qpos)

    @property
    def qvel(self) -> Array:
        return copy(self._qvel)
