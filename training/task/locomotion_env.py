"""Vectorized ANYmal C velocity-tracking env (thesis §3.3): one class, explicit reset/step.

Composition, each piece defined once elsewhere:
  physics      anymal_sim.backends.make_world: BatchWorld (mujoco.batch, C++ threads, no
               per-env Python loop), or WarpWorld (MuJoCo Warp) with `backend: warp`
  actuator     actuator_net (IdealPD runs inside MuJoCo; learned/SEA models every 5 ms substep)
  friction     terrain_manager.FrictionSampler (FI 0.0/0.1/0.5/1.0, RR, RI or a schedule)
  observation  rl2_controller.observation.build_observation (48-D, or 45-D "no_lin_vel")
  privileged   `privileged_observation()` for the asymmetric critic, `estimator_targets()`
               (true μ and base velocity) for the supervised ground estimator
  rewards      rl2_controller.rewards (Table 3.2 terms x dt)
  commands     training.task.velocity_commands.VelocityCommand
Envs that terminate (base contact, divergence) or time out (20 s, or the base within 3 m of the
height field's edge: truncations) are reset inside `step`; the returned observation is then the
first one of the new episode.

Arrays (`EnvConfig.arrays`): the per-step state and math are numpy on the host, or torch
tensors on the Warp world's device, by the same code (anymal_sim.array_namespace). What stays
on the host either way is event bookkeeping: the random draws (resets, pushes, commands,
friction), the timers that schedule them, and the curriculum; per step that is the done mask
(device -> host) and the commands (host -> device), never the robots' state.
"""

from __future__ import annotations

import numpy as np

from actuator_net.base import Actuator
from actuator_net.ideal_pd import IdealPD
from anymal_sim import constants
from anymal_sim.array_namespace import (
    Array,
    Uniform,
    array_namespace,
    concat_float32,
    like,
    to_float,
    to_numpy,
    torch_inference,
    zeros,
)
from anymal_sim.backends import make_world
from anymal_sim.model import HeightField
from anymal_sim.randomize import sample_reset_state
from anymal_sim.world_readings import yaw_from_quat
from rl2_controller import observation as obs_lib
from rl2_controller import rewards as rew
from terrain_manager.friction import FrictionSampler
from terrain_manager.height_scan import height_scan
from terrain_manager.terrain import Terrain, build_terrain
from training.task.env_config import EnvConfig, PushConfig
from training.task.pushes import RandomPushes
from training.task.terrain_curriculum import TerrainPlacement
from training.task.velocity_commands import VelocityCommand

__all__ = ["EnvConfig", "LocomotionEnv", "PushConfig"]


class LocomotionEnv:
    """`num_envs` ANYmal C robots tracking random velocity commands on flat ground.

    Args:
        cfg: environment config.
        num_envs: number of parallel robots.
        actuator: joint-target-to-torque model (default: ideal PD Kp 80, Kd 2).
        seed: seed of every random draw in the env.

    """

    def __init__(
        self,
        cfg: EnvConfig | None = None,
        num_envs: int = 1,
        actuator: Actuator | None = None,
        seed: int = 0,
    ) -> None:
        self.cfg = cfg = cfg or EnvConfig()
        self.num_envs = n = num_envs
        self.rng = np.random.default_rng(seed)
        self.terrain: Terrain | None = None
        hfield = None
        if cfg.terrain is not None and cfg.terrain.kind != "flat":
            self.terrain = build_terrain(cfg.terrain)
            hfield = HeightField(self.terrain.heights_m, self.terrain.horizontal_scale_m)
        self.arrays = cfg.resolved_arrays
        self.world = make_world(
            cfg.backend, n, cfg.device, cfg.nthread, cfg.solver, hfield, self.arrays
        )
        self._ref = self.world.joint_pos_rad  # the kind, device and float type of env arrays
        self.placement = TerrainPlacement(
            self.terrain, n, cfg.terrain.max_init_level if self.terrain else 0, self.rng
        )
        self.actuator = actuator or IdealPD()
        if self.actuator.mujoco_pd_gains is not None:
            self.world.set_pd_mode(*self.actuator.mujoco_pd_gains)
        else:
            self.world.set_torque_mode()
        self.friction = FrictionSampler(
            cfg.friction, n, self.rng, cfg.friction_random_range, cfg.friction_ri_interval_s
        )
        self.commands = VelocityCommand(cfg.commands, n, self.rng)
        self.feet = rew.FeetAirTime(n, like=self._ref)
        balance = "feet_stance_balance" in cfg.reward_weights.as_dict()  # its state only if used
        self.stance_share = rew.StanceShare(n, like=self._ref) if balance else None
        self.obs_dim = obs_lib.obs_dim(cfg.observation, cfg.height_scan)
        self.privileged_dim = obs_lib.privileged_dim(self.terrain is not None)
        self.estimator_dim = len(obs_lib.ESTIMATOR_OUTPUTS)
        self.action_dim = constants.NUM_JOINTS
        self.max_episode_steps = round(cfg.episode_length_s / constants.POLICY_DT_S)
        noise = obs_lib.noise_scale_vector(cfg.height_scan, cfg.observation)
        ref = self._ref
        self._noise = like(noise, ref, "float32")
        self._noise_draws = Uniform(ref, self.rng, seed)  # torch: a generator on the device
        self.episode_step = zeros((n,), ref, "int64")
        self.last_action = zeros((n, constants.NUM_JOINTS), ref)
        self.last_joint_vel = zeros((n, constants.NUM_JOINTS), ref)
        self.pushes = RandomPushes(cfg.push, n, self.rng, ref)
        self.episode_return = zeros((n,), ref)
        self.episode_terms = {k: zeros((n,), ref) for k in cfg.reward_weights.as_dict()}
        self.episode_lin_err_sum = zeros((n,), ref)
        self.episode_foot_down_steps = zeros((n, len(constants.FOOT_NAMES)), ref)
        self.diverged_count = 0
        self.out_of_bounds_count = 0
        self._obs = zeros((n, self.obs_dim), ref)

    # ------------------------------------------------------------------------------ reset
    @torch_inference
    def reset(self) -> Array:
        """Reset every env and return the first observation (N, 48).

        No episode lies behind this reset, so the terrain curriculum keeps the levels it has
        (initial, or restored from a checkpoint) instead of judging where the robots stand.
        """
        self._reset_envs(np.arange(self.num_envs), curriculum=False)
        self._obs = self._observe()
        return self._obs

    @torch_inference
    def randomize_episode_progress(self) -> None:
        """Spread episode start times so time-outs do not all happen at once (rsl_rl init)."""
        steps = self.rng.integers(0, self.max_episode_steps, self.num_envs)
        self.episode_step[:] = like(steps, self.episode_step)

    # ------------------------------------------------------------------------------ terrain
    # Where each robot spawns and its curriculum level: `placement` (TerrainPlacement).
    def set_terrain_levels(self, levels: np.ndarray) -> None:
        """Put each env on the tile of its terrain type at `levels` (e.g. a resumed curriculum);
        takes effect at each env's next reset.
        """
        self.placement.set_levels(levels)

    def _reset_envs(self, ids: np.ndarray, curriculum: bool = True) -> None:
        """Start new episodes in envs `ids` (host indices; draws on the host, state where the
        env's arrays are).
        """
        if ids.size == 0:
            return
        host_ids, ids = ids, like(ids, self._ref, "int64")
        if curriculum and self.terrain is not None and self.cfg.terrain.curriculum:
            base_xy = to_numpy(self.world.base_pos_w)[host_ids, :2]
            command_xy = self.commands.command[host_ids, 0:2]
            commanded_m = np.linalg.norm(command_xy, axis=1) * self.cfg.episode_length_s
            self.placement.update(host_ids, base_xy, commanded_m, self.cfg.terrain.tile_size_m)
        state = sample_reset_state(self.rng, host_ids.size, self.cfg.reset_randomization)
        state["base_pos"] = state["base_pos"] + self.placement.origin_w[host_ids]
        self.world.reset(host_ids, **state)
        self.friction.reset(host_ids)
        self.world.set_ground_friction(host_ids, self.friction.coefficient[host_ids])
        self.commands.resample(host_ids)
        self.feet.reset(ids)
        if self.stance_share is not None:
            self.stance_share.reset(ids)
        self.actuator.reset(host_ids)
        self.episode_step[ids] = 0
        self.last_action[ids] = 0.0
        self.last_joint_vel[ids] = self.world.joint_vel_rad_s[ids]
        self.pushes.reset(host_ids, ids)
        self.episode_return[ids] = 0.0
        self.episode_lin_err_sum[ids] = 0.0
        self.episode_foot_down_steps[ids] = 0.0
        for v in self.episode_terms.values():
            v[ids] = 0.0

    # ------------------------------------------------------------------------------ step
    @torch_inference
    def step(self, action: Array) -> tuple[Array, Array, Array, Array, dict]:
        """Apply raw actions (N, 12) for one 20 ms policy step.

        Returns:
            obs (N, 48) float32, reward (N,), terminated (N,) bool, truncated (N,) bool, info
            with per-term rewards ("reward_terms"), the unclipped thesis-scale reward
            ("thesis_reward"), tracking errors, and "episode" stats (host numpy) of envs that
            just ended. Arrays are of the env's kind (`arrays`); actions may be either kind.

        """
        action = self._as_env_array(action)
        if tuple(action.shape) != (self.num_envs, constants.NUM_JOINTS):
            raise ValueError(
                f"action must have shape ({self.num_envs}, 12), got {tuple(action.shape)}"
            )
        xp = array_namespace(action)
        if not bool(xp.all(xp.isfinite(action))):
            raise ValueError("action contains NaN or Inf")
        action = xp.clip(action, -self.cfg.action_clip, self.cfg.action_clip)
        targets = constants.joint_targets_from_action(action)
        self._advance_physics(targets)

        dt = constants.POLICY_DT_S
        self.episode_step += 1
        self._apply_friction_changes(self.friction.step(dt))
        self.pushes.step(self.world, dt)

        w = self.world
        base_lin_vel_b = w.base_lin_vel_b
        base_ang_vel_b = w.base_ang_vel_b
        joint_vel = w.joint_vel_rad_s
        joint_acc = (joint_vel - self.last_joint_vel) / dt
        in_contact = w.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N
        first_contact, last_air = self.feet.update(in_contact, dt)
        if self.stance_share is not None:
            self.stance_share.update(in_contact, dt)
        command = like(self.commands.command, self._ref)  # host draws, device math
        terms = rew.reward_terms(
            self.cfg.reward_weights,
            command,
            base_lin_vel_b,
            base_ang_vel_b,
            w.joint_torque_nm,
            joint_acc,
            action,
            self.last_action,
            first_contact,
            last_air,
            w.thigh_contacts,
            dt,
            **self._gait_inputs(),
        )
        thesis_reward = sum(terms.values())
        reward = (
            xp.clip(thesis_reward, 0.0, None) if self.cfg.only_positive_rewards else thesis_reward
        )
        lin_err = xp.sqrt(((command[:, 0:2] - base_lin_vel_b[:, 0:2]) ** 2).sum(1))
        ang_err = abs(command[:, 2] - base_ang_vel_b[:, 2])

        diverged = w.diverged()
        self.diverged_count += int(diverged.sum())
        terminated = w.base_contact | diverged
        out_of_bounds = self.placement.out_of_bounds(w.base_pos_w)
        self.out_of_bounds_count += int(out_of_bounds.sum())
        truncated = ((self.episode_step >= self.max_episode_steps) | out_of_bounds) & ~terminated
        if bool(diverged.any()):  # never hand NaN/absurd values to the learner or logs: 0
            reward = xp.where(diverged, 0.0, reward)
            thesis_reward = xp.where(diverged, 0.0, thesis_reward)
            terms = {k: xp.where(diverged, 0.0, v) for k, v in terms.items()}
            lin_err = xp.where(diverged, 0.0, lin_err)
            ang_err = xp.where(diverged, 0.0, ang_err)

        self.episode_return += thesis_reward
        self.episode_lin_err_sum += lin_err
        self.episode_foot_down_steps += in_contact
        for k, v in terms.items():
            self.episode_terms[k] += v
        self.last_action = action
        self.last_joint_vel = joint_vel
        self.commands.step(dt)

        info = {
            "reward_terms": terms,
            "thesis_reward": thesis_reward,
            "lin_vel_error_m_s": lin_err,
            "ang_vel_error_rad_s": ang_err,
        }
        done = np.nonzero(to_numpy(terminated | truncated))[0]  # the one mask sent to the host
        if done.size:
            at = like(done, self._ref, "int64")
            steps = np.maximum(to_numpy(self.episode_step[at]), 1)
            info["episode"] = {
                "env_ids": done,
                "return": to_numpy(self.episode_return[at]),
                "length_steps": to_numpy(self.episode_step[at]),
                "fell": to_numpy(terminated[at]),
                "lin_vel_error_m_s": to_numpy(self.episode_lin_err_sum[at]) / steps,
                "foot_down_fraction": to_numpy(self.episode_foot_down_steps[at]) / steps[:, None],
                "terms": {k: to_numpy(v[at]) for k, v in self.episode_terms.items()},
            }
            self._reset_envs(done)
        self._obs = self._observe()
        return self._obs, reward, terminated, truncated, info

    def _gait_inputs(self) -> dict[str, object]:
        """Inputs of the non-thesis gait terms, read only when their weight is not 0 (V9)."""
        active = self.cfg.reward_weights.as_dict()
        out: dict[str, object] = {"base_height_target_m": self.cfg.base_height_target_m}
        if "feet_slide" in active or "feet_slide_grip" in active:
            out["foot_contact_slip_m_s"] = self.world.foot_contact_slip_vel_m_s
        if "feet_slide_grip" in active:
            out["ground_friction"] = like(self.friction.coefficient, self._ref)
        if "base_height_l2" in active:
            out["base_height_m"] = self.base_height_above_ground_m()
        if "feet_held_up" in active:
            out["air_time_s"] = self.feet.air_time_s
        if "feet_stance_balance" in active:
            out["stance_share"] = self.stance_share.share
        return out

    def base_height_above_ground_m(self) -> Array:
        """(N,) base height above the ground under it (the height field's, on rough ground)."""
        pos = self.world.base_pos_w
        if self.terrain is None:
            return pos[:, 2]
        return pos[:, 2] - self.terrain.height_at(pos[:, 0], pos[:, 1])

    def _advance_physics(self, targets: Array) -> None:
        if self.actuator.mujoco_pd_gains is not None:
            self.world.step(targets, nstep=constants.DECIMATION)
            return
        # numpy actuator models under torch arrays cost a host copy of the joint state and the
        # torques per physics step; DeviceLearnedActuator takes the tensors (docs/GPU.md)
        keep = self.arrays == "torch" and getattr(self.actuator, "takes_tensors", False)
        host = (lambda x: x) if keep else to_numpy
        targets = host(targets)
        for _ in range(constants.DECIMATION):
            q, qd = host(self.world.joint_pos_rad), host(self.world.joint_vel_rad_s)
            self.world.step(self.actuator.torques(targets, q, qd), nstep=1)

    def _apply_friction_changes(self, ids: np.ndarray) -> None:
        if ids.size:
            self.world.set_ground_friction(ids, self.friction.coefficient[ids])

    # ------------------------------------------------------------------------------ observation
    def _as_env_array(self, action: Array) -> Array:
        """Actions in the env's kind and float type (a host copy, or an upload, if needed)."""
        if self.arrays == "numpy":
            return np.asarray(to_numpy(action), dtype=np.float64)
        return like(action, self._ref) if isinstance(action, np.ndarray) else action.to(self._ref)

    def _observe(self) -> Array:
        w = self.world
        scan = None
        if self.cfg.height_scan:
            scan = height_scan(self.terrain, w.base_pos_w, yaw_from_quat(w.base_quat_wxyz))
        obs = obs_lib.build_observation(
            w.base_lin_vel_b,
            w.base_ang_vel_b,
            w.projected_gravity_b,
            like(self.commands.command, self._ref),
            w.joint_pos_rad,
            w.joint_vel_rad_s,
            self.last_action,
            scan,
            self.cfg.observation,
        )
        if self.cfg.observation_noise:
            obs += self._noise * self._noise_draws(obs.shape, -1.0, 1.0)
        return obs

    # ------------------------------------------------------------------------------ privileged
    @torch_inference
    def privileged_observation(self) -> Array:
        """(N, privileged_dim) float32 simulator truths for the critic, same state as the obs.

        Layout: rl2_controller.observation.PRIVILEGED_TERMS (+ the noise-free height scan on
        rough ground). Never given to the actor.
        """
        w = self.world
        force = w.foot_contact_force_n
        base_z = self.base_height_above_ground_m()
        parts = [
            like(self.friction.static[:, None], force),
            like(self.friction.dynamic[:, None], force),
            force,
            w.foot_slip_vel_m_s,
            to_float(force > constants.CONTACT_FORCE_THRESHOLD_N, force),
            base_z[:, None],
            w.base_lin_vel_b,
            w.base_ang_vel_b,
            self.pushes.last_push_w,
            self.pushes.time_since_push_s[:, None],
        ]
        if self.terrain is not None:
            parts.append(height_scan(self.terrain, w.base_pos_w, yaw_from_quat(w.base_quat_wxyz)))
        out = concat_float32(parts, axis=1)
        assert out.shape[1] == self.privileged_dim
        return out

    @torch_inference
    def estimator_targets(self) -> Array:
        """(N, 4) float32 what the ground estimator learns: MuJoCo's μ in force and the true
        base linear velocity (base frame), in `ESTIMATOR_OUTPUTS` order.
        """
        mu = like(self.friction.coefficient[:, None], self._ref)
        return concat_float32([mu, self.world.base_lin_vel_b], axis=1)
