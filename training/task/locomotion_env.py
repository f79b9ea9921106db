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
"""

from __future__ import annotations

import numpy as np

from actuator_net.base import Actuator
from actuator_net.ideal_pd import IdealPD
from anymal_sim import constants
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
from training.task.terrain_curriculum import next_terrain_levels
from training.task.velocity_commands import VelocityCommand

__all__ = ["EnvConfig", "LocomotionEnv", "PushConfig"]

OUT_OF_BOUNDS_MARGIN_M = 3.0  # IsaacLab's distance_buffer of terrain_out_of_bounds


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
        self.world = make_world(cfg.backend, n, cfg.device, cfg.nthread, cfg.solver, hfield)
        self._init_terrain_levels()
        self.actuator = actuator or IdealPD()
        if self.actuator.mujoco_pd_gains is not None:
            self.world.set_pd_mode(*self.actuator.mujoco_pd_gains)
        else:
            self.world.set_torque_mode()
        self.friction = FrictionSampler(
            cfg.friction, n, self.rng, cfg.friction_random_range, cfg.friction_ri_interval_s
        )
        self.commands = VelocityCommand(cfg.commands, n, self.rng)
        self.feet = rew.FeetAirTime(n)
        self.obs_dim = obs_lib.obs_dim(cfg.observation, cfg.height_scan)
        self.privileged_dim = obs_lib.privileged_dim(self.terrain is not None)
        self.estimator_dim = len(obs_lib.ESTIMATOR_OUTPUTS)
        self.action_dim = constants.NUM_JOINTS
        self.max_episode_steps = round(cfg.episode_length_s / constants.POLICY_DT_S)
        noise = obs_lib.noise_scale_vector(cfg.height_scan, cfg.observation)
        self._noise = noise.astype(np.float32)
        self.episode_step = np.zeros(n, dtype=np.int64)
        self.last_action = np.zeros((n, constants.NUM_JOINTS))
        self.last_joint_vel = np.zeros((n, constants.NUM_JOINTS))
        self.push_time_left_s = np.zeros(n)
        self.last_push_w = np.zeros((n, 2))  # privileged: the last kick and its age
        self.time_since_push_s = np.full(n, obs_lib.LAST_PUSH_AGE_CAP_S)
        self.episode_return = np.zeros(n)
        self.episode_terms = {k: np.zeros(n) for k in cfg.reward_weights.as_dict()}
        self.episode_lin_err_sum = np.zeros(n)
        self.diverged_count = 0
        self.out_of_bounds_count = 0
        self._obs = np.zeros((n, self.obs_dim), dtype=np.float32)

    # ------------------------------------------------------------------------------ reset
    def reset(self) -> np.ndarray:
        """Reset every env and return the first observation (N, 48).

        No episode lies behind this reset, so the terrain curriculum keeps the levels it has
        (initial, or restored from a checkpoint) instead of judging where the robots stand.
        """
        self._reset_envs(np.arange(self.num_envs), curriculum=False)
        self._obs = self._observe()
        return self._obs

    def randomize_episode_progress(self) -> None:
        """Spread episode start times so time-outs do not all happen at once (rsl_rl init)."""
        self.episode_step[:] = self.rng.integers(0, self.max_episode_steps, self.num_envs)

    # ------------------------------------------------------------------------------ terrain
    def _init_terrain_levels(self) -> None:
        """Spread envs evenly over terrain types; start at random levels <= max_init_level."""
        n = self.num_envs
        self.terrain_type = np.zeros(n, dtype=np.int64)
        self.terrain_level = np.zeros(n, dtype=np.int64)
        self.env_origin_w = np.zeros((n, 3))
        if self.terrain is None:
            return
        levels, types = self.terrain.origins_w.shape[:2]
        self.terrain_type = (np.arange(n) * types) // n
        top = min(self.cfg.terrain.max_init_level, levels - 1)
        self.set_terrain_levels(self.rng.integers(0, top + 1, n))

    def set_terrain_levels(self, levels: np.ndarray) -> None:
        """Put each env on the tile of its terrain type at `levels` (e.g. a resumed curriculum);
        takes effect at each env's next reset.
        """
        levels = np.asarray(levels, dtype=np.int64)
        num_levels = 1 if self.terrain is None else self.terrain.origins_w.shape[0]
        if levels.shape != (self.num_envs,) or levels.min() < 0 or levels.max() >= num_levels:
            raise ValueError(
                f"terrain levels must be {self.num_envs} integers in [0, {num_levels}), got "
                f"shape {levels.shape}, range [{levels.min()}, {levels.max()}]"
            )
        if self.terrain is None:
            return
        self.terrain_level = levels.copy()
        self.env_origin_w = self.terrain.origins_w[self.terrain_level, self.terrain_type].copy()

    def _out_of_bounds(self) -> np.ndarray:
        """(N,) base within OUT_OF_BOUNDS_MARGIN_M of the height field's edge.

        Past the edge there is no ground: a robot would fall for the rest of the episode. As in
        IsaacLab's `terrain_out_of_bounds` the episode ends as a time-out (not a fall).
        """
        if self.terrain is None:
            return np.zeros(self.num_envs, dtype=bool)
        half_x, half_y = self.terrain.half_extent_m
        pos = self.world.base_pos_w
        margin = OUT_OF_BOUNDS_MARGIN_M
        return (np.abs(pos[:, 0]) > half_x - margin) | (np.abs(pos[:, 1]) > half_y - margin)

    def _update_terrain_curriculum(self, ids: np.ndarray) -> None:
        """The curriculum's level rule (terrain_curriculum) for the envs `ids` that just ended."""
        if self.terrain is None or not self.cfg.terrain.curriculum or ids.size == 0:
            return
        offset = self.world.base_pos_w[ids, :2] - self.env_origin_w[ids, :2]
        walked = np.linalg.norm(offset, axis=1)
        commanded = (
            np.linalg.norm(self.commands.command[ids, 0:2], axis=1) * self.cfg.episode_length_s
        )
        self.terrain_level[ids] = next_terrain_levels(
            self.terrain_level[ids], walked, commanded, self.cfg.terrain.tile_size_m,
            self.terrain.origins_w.shape[0], self.rng,
        )  # fmt: skip
        self.env_origin_w[ids] = self.terrain.origins_w[
            self.terrain_level[ids], self.terrain_type[ids]
        ]

    def _reset_envs(self, ids: np.ndarray, curriculum: bool = True) -> None:
        if ids.size == 0:
            return
        if curriculum:
            self._update_terrain_curriculum(ids)
        state = sample_reset_state(self.rng, ids.size, self.cfg.reset_randomization)
        state["base_pos"] = state["base_pos"] + self.env_origin_w[ids]
        self.world.reset(ids, **state)
        self.friction.reset(ids)
        self.world.set_ground_friction(ids, self.friction.coefficient[ids])
        self.commands.resample(ids)
        self.feet.reset(ids)
        self.actuator.reset(ids)
        self.episode_step[ids] = 0
        self.last_action[ids] = 0.0
        self.last_joint_vel[ids] = self.world.joint_vel_rad_s[ids]
        self.push_time_left_s[ids] = self.rng.uniform(*self.cfg.push.interval_s, ids.size)
        self.last_push_w[ids] = 0.0
        self.time_since_push_s[ids] = obs_lib.LAST_PUSH_AGE_CAP_S
        self.episode_return[ids] = 0.0
        self.episode_lin_err_sum[ids] = 0.0
        for v in self.episode_terms.values():
            v[ids] = 0.0

    # ------------------------------------------------------------------------------ step
    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Apply raw actions (N, 12) for one 20 ms policy step.

        Returns:
            obs (N, 48) float32, reward (N,), terminated (N,) bool, truncated (N,) bool, info
            with per-term rewards ("reward_terms"), the unclipped thesis-scale reward
            ("thesis_reward"), tracking errors, and "episode" stats of envs that just ended.

        """
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.num_envs, constants.NUM_JOINTS):
            raise ValueError(f"action must have shape ({self.num_envs}, 12), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError("action contains NaN or Inf")
        action = np.clip(action, -self.cfg.action_clip, self.cfg.action_clip)
        targets = constants.joint_targets_from_action(action)
        self._advance_physics(targets)

        dt = constants.POLICY_DT_S
        self.episode_step += 1
        self._apply_friction_changes(self.friction.step(dt))
        self._apply_pushes(dt)

        w = self.world
        base_lin_vel_b = w.base_lin_vel_b
        base_ang_vel_b = w.base_ang_vel_b
        joint_vel = w.joint_vel_rad_s
        joint_acc = (joint_vel - self.last_joint_vel) / dt
        in_contact = w.foot_contact_force_n > constants.CONTACT_FORCE_THRESHOLD_N
        first_contact, last_air = self.feet.update(in_contact, dt)
        command = self.commands.command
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
            np.maximum(thesis_reward, 0.0) if self.cfg.only_positive_rewards else thesis_reward
        )
        lin_err = np.linalg.norm(command[:, 0:2] - base_lin_vel_b[:, 0:2], axis=1)
        ang_err = np.abs(command[:, 2] - base_ang_vel_b[:, 2])

        diverged = w.diverged()
        self.diverged_count += int(diverged.sum())
        terminated = w.base_contact | diverged
        out_of_bounds = self._out_of_bounds()
        self.out_of_bounds_count += int(out_of_bounds.sum())
        truncated = ((self.episode_step >= self.max_episode_steps) | out_of_bounds) & ~terminated
        if diverged.any():  # never hand NaN/absurd values to the learner or the logs: score 0
            reward = np.where(diverged, 0.0, reward)
            thesis_reward = np.where(diverged, 0.0, thesis_reward)
            terms = {k: np.where(diverged, 0.0, v) for k, v in terms.items()}
            lin_err = np.where(diverged, 0.0, lin_err)
            ang_err = np.where(diverged, 0.0, ang_err)

        self.episode_return += thesis_reward
        self.episode_lin_err_sum += lin_err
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
        done = np.nonzero(terminated | truncated)[0]
        if done.size:
            steps = np.maximum(self.episode_step[done], 1)
            info["episode"] = {
                "env_ids": done,
                "return": self.episode_return[done].copy(),
                "length_steps": self.episode_step[done].copy(),
                "fell": terminated[done].copy(),
                "lin_vel_error_m_s": self.episode_lin_err_sum[done] / steps,
                "terms": {k: v[done].copy() for k, v in self.episode_terms.items()},
            }
            self._reset_envs(done)
        self._obs = self._observe()
        return self._obs, reward, terminated, truncated, info

    def _gait_inputs(self) -> dict[str, object]:
        """Inputs of the non-thesis gait terms, read only when their weight is not 0 (V9)."""
        active = self.cfg.reward_weights.as_dict()
        out: dict[str, object] = {"base_height_target_m": self.cfg.base_height_target_m}
        if "feet_slide" in active:
            out["foot_contact_slip_m_s"] = self.world.foot_contact_slip_vel_m_s
        if "base_height_l2" in active:
            out["base_height_m"] = self.base_height_above_ground_m()
        return out

    def base_height_above_ground_m(self) -> np.ndarray:
        """(N,) base height above the ground under it (the height field's, on rough ground)."""
        pos = self.world.base_pos_w
        if self.terrain is None:
            return pos[:, 2]
        return pos[:, 2] - self.terrain.height_at(pos[:, 0], pos[:, 1])

    def _advance_physics(self, targets: np.ndarray) -> None:
        if self.actuator.mujoco_pd_gains is not None:
            self.world.step(targets, nstep=constants.DECIMATION)
            return
        for _ in range(constants.DECIMATION):
            tau = self.actuator.torques(
                targets, self.world.joint_pos_rad, self.world.joint_vel_rad_s
            )
            self.world.step(tau, nstep=1)

    def _apply_friction_changes(self, ids: np.ndarray) -> None:
        if ids.size:
            self.world.set_ground_friction(ids, self.friction.coefficient[ids])

    def _apply_pushes(self, dt: float) -> None:
        if not self.cfg.push.enabled:
            return
        self.time_since_push_s = np.minimum(
            self.time_since_push_s + dt, obs_lib.LAST_PUSH_AGE_CAP_S
        )
        self.push_time_left_s -= dt
        due = np.nonzero(self.push_time_left_s <= 0)[0]
        if due.size:
            v = self.cfg.push.velocity_half_range_m_s
            kick = np.zeros((due.size, 3))
            kick[:, 0:2] = self.rng.uniform(-v, v, (due.size, 2))
            self.world.add_base_velocity_w(due, kick)
            self.last_push_w[due] = kick[:, 0:2]
            self.time_since_push_s[due] = 0.0
            self.push_time_left_s[due] = self.rng.uniform(*self.cfg.push.interval_s, due.size)

    # ------------------------------------------------------------------------------ observation
    def _observe(self) -> np.ndarray:
        w = self.world
        scan = None
        if self.cfg.height_scan:
            scan = height_scan(self.terrain, w.base_pos_w, yaw_from_quat(w.base_quat_wxyz))
        obs = obs_lib.build_observation(
            w.base_lin_vel_b,
            w.base_ang_vel_b,
            w.projected_gravity_b,
            self.commands.command,
            w.joint_pos_rad,
            w.joint_vel_rad_s,
            self.last_action,
            scan,
            self.cfg.observation,
        )
        if self.cfg.observation_noise:
            obs += self._noise * self.rng.uniform(-1.0, 1.0, obs.shape).astype(np.float32)
        return obs

    # ------------------------------------------------------------------------------ privileged
    def privileged_observation(self) -> np.ndarray:
        """(N, privileged_dim) float32 simulator truths for the critic, same state as the obs.

        Layout: rl2_controller.observation.PRIVILEGED_TERMS (+ the noise-free height scan on
        rough ground). Never given to the actor.
        """
        w = self.world
        force = w.foot_contact_force_n
        base_z = self.base_height_above_ground_m()
        parts = [
            self.friction.static[:, None],
            self.friction.dynamic[:, None],
            force,
            w.foot_slip_vel_m_s,
            (force > constants.CONTACT_FORCE_THRESHOLD_N).astype(np.float64),
            base_z[:, None],
            w.base_lin_vel_b,
            w.base_ang_vel_b,
            self.last_push_w,
            self.time_since_push_s[:, None],
        ]
        if self.terrain is not None:
            parts.append(height_scan(self.terrain, w.base_pos_w, yaw_from_quat(w.base_quat_wxyz)))
        out = np.concatenate(parts, axis=1, dtype=np.float32)
        assert out.shape[1] == self.privileged_dim
        return out

    def estimator_targets(self) -> np.ndarray:
        """(N, 4) float32 what the ground estimator learns: MuJoCo's μ in force and the true
        base linear velocity (base frame), in `ESTIMATOR_OUTPUTS` order.
        """
        mu = self.friction.coefficient[:, None]
        return np.concatenate([mu, self.world.base_lin_vel_b], axis=1, dtype=np.float32)
