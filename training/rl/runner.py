"""On-policy runner: rollout loop, logging (CSV + TensorBoard), checkpoints and resume.

One iteration = `num_steps_per_env` env steps of all envs (under inference mode) followed by
one PPO update. Returns are logged on the thesis's reward scale (the env's unclipped
`thesis_reward`) even when training uses legged_gym's zero-clipped reward.
A resume restores weights, normalizer, optimizer, learning rate, RNG states, the per-env GRU
state, counters, the command/penalty curriculum and each env's terrain level; the physics is not
in the checkpoint, so resumed envs start new episodes (for RL² that is just the next episode of
the same trial), at random points of the episode clock as at the start: started together, their
time-outs would all fall in one iteration and stay bunched for several episodes.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from anymal_sim.array_namespace import array_namespace
from rl2_controller.checkpoint import (
    CheckpointError,
    load_checkpoint,
    policy_metadata,
    save_checkpoint,
)
from rl2_controller.export import export_policy
from rl2_controller.networks import make_actor_critic
from training.rl.config import ConfigError, to_dict
from training.rl.logger import (
    EpisodeAccumulator,
    OtherProcessesLoad,
    ProgressLog,
    truncate_progress,
)
from training.rl.ppo import PPO
from training.rl.reward_shaping import training_reward
from training.rl.storage import RolloutStorage
from training.rl.train_config import TrainConfig
from training.task.locomotion_env import LocomotionEnv


class Runner:
    """Train one policy on `env` into `out_dir` (config.yaml, progress.csv, tb/, checkpoints/,
    policy/), as rsl_rl's `OnPolicyRunner(env, cfg)`.

    Args:
        env: the task env, built with `cfg.env`, `cfg.runner.num_envs` and `cfg.runner.seed`.
        cfg: full training config.
        out_dir: run directory.
        actuator_name: recorded in checkpoint metadata ("ideal_pd" or "learned").

    """

    def __init__(
        self,
        env: LocomotionEnv,
        cfg: TrainConfig,
        out_dir: str | Path,
        actuator_name: str = "ideal_pd",
    ) -> None:
        self.cfg, self.out = cfg, Path(out_dir)
        self.actuator_name = actuator_name
        r = cfg.runner
        if env.num_envs != r.num_envs:
            raise ValueError(f"env has {env.num_envs} envs, runner.num_envs is {r.num_envs}")
        if cfg.model.is_recurrent and r.num_steps_per_env % cfg.model.seq_len:
            raise ValueError(
                f"num_steps_per_env {r.num_steps_per_env} must be a multiple of seq_len "
                f"{cfg.model.seq_len}"
            )
        torch.set_num_threads(r.torch_threads)
        torch.manual_seed(r.seed)
        self.env = env
        # The training device (env.device): Warp's physics and the PPO update. Every tensor is
        # created on it explicitly (tests/training/rl/test_device_placement.py).
        self.device = torch.device(cfg.env.device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise ConfigError(
                f"device {cfg.env.device}: torch {torch.__version__} sees no CUDA device (a CPU "
                "build, or no GPU): install a CUDA build of torch for GPU training (docs/GPU.md)"
            )
        with self.device:
            self.model = make_actor_critic(
                self.env.obs_dim, self.env.action_dim, cfg.model, r.num_envs,
                privileged_dim=self.env.privileged_dim, estimator_dim=self.env.estimator_dim,
            )  # fmt: skip
        hidden = self.model.hidden_shape(r.num_envs)
        storage = RolloutStorage(
            r.num_steps_per_env, r.num_envs, self.env.obs_dim, self.env.action_dim,
            (hidden[0], hidden[2]) if self.model.is_recurrent else None,
            privileged_dim=self.model.privileged_dim,
            estimator_dim=self.env.estimator_dim if self.model.estimator is not None else 0,
            device=self.device,
        )  # fmt: skip
        self.alg = PPO(self.model, storage, cfg.ppo)
        self.iteration, self.env_steps, self.wall_s = 0, 0, 0.0
        self.last_losses: dict[str, float] = {}
        self._episode_stats: dict[str, float] = {}
        terms = sorted(cfg.env.reward_weights.as_dict())
        self._progress = ProgressLog(self.out, terms)
        self._other_load = OtherProcessesLoad()
        self.penalty_scale = 1.0
        weights = cfg.env.reward_weights.as_dict()
        self._penalties = {k for k, w in weights.items() if w < 0}
        self._shaped = cfg.runner.shapes_reward
        if self._shaped and cfg.env.only_positive_rewards:  # as validate(), for unvalidated cfgs
            raise ValueError("use runner.clip_reward_at_zero with penalty shaping, not env's")

    # ------------------------------------------------------------------ metadata/checkpoints
    def metadata(self) -> dict[str, Any]:
        return policy_metadata(
            self.cfg.model, self.env.obs_dim, self.env.action_dim, self.cfg.env.friction,
            self.actuator_name, observation=self.cfg.env.observation, iteration=self.iteration,
            env_steps=self.env_steps, wall_clock_s=round(self.wall_s, 1),
            seed=self.cfg.runner.seed,
        )  # fmt: skip

    def save(self, path: str | Path | None = None) -> Path:
        path = Path(path) if path else self.out / "checkpoints" / "last.pt"
        h = self.model.get_hidden_state()
        return save_checkpoint(
            path,
            self.metadata(),
            model=self.model.state_dict(),
            algorithm=self.alg.state_dict(),
            train_config=to_dict(self.cfg),
            counters={"iteration": self.iteration, "env_steps": self.env_steps,
                      "wall_s": self.wall_s, "command_scale": float(self.env.commands.scale)},
            hidden=h.cpu() if h is not None else torch.zeros(0, device="cpu"),
            terrain_level=torch.from_numpy(self.env.placement.level.copy()),
            rng={"torch": torch.get_rng_state(), "numpy_env": _np_state(self.env.rng)},
        )  # fmt: skip

    def load(self, path: str | Path) -> None:
        data = load_checkpoint(path)
        meta = data["metadata"]
        if meta["algo"] != self.cfg.model.architecture:
            raise CheckpointError(
                f"{path}: checkpoint architecture {meta['algo']} != configured "
                f"{self.cfg.model.architecture}"
            )
        self.model.load_state_dict(data["model"])
        self.alg.load_state_dict(data["algorithm"])
        c = data["counters"]
        self.iteration, self.env_steps, self.wall_s = c["iteration"], c["env_steps"], c["wall_s"]
        truncate_progress(self.out / "progress.csv", self.iteration)
        self.env.commands.scale = c["command_scale"]
        if self.model.is_recurrent:
            if data["hidden"].shape != self.model.hidden_shape(self.cfg.runner.num_envs):
                raise CheckpointError(f"{path}: hidden state was saved with another num_envs")
            self.model.set_hidden_state(data["hidden"].to(self.device))
        if "terrain_level" in data:  # checkpoints before it was saved restart at initial levels
            levels = data["terrain_level"].numpy()
            try:
                self.env.set_terrain_levels(levels)
            except ValueError as exc:
                raise CheckpointError(f"{path} does not fit this terrain: {exc}") from exc
        torch.set_rng_state(data["rng"]["torch"])
        self.env.rng.bit_generator.state = _np_unstate(data["rng"]["numpy_env"])

    def init_from(self, path: str | Path) -> None:
        """Start from another run's model (fine-tuning with a changed reward, say).

        Only the model: optimizer, counters, RNG and curricula start as a fresh run's, so the
        budget and the curves count this run's samples alone. The other run must have this
        run's architecture and observation; a different training condition or actuator is
        allowed (that is what fine-tuning is for).
        """
        data = load_checkpoint(path)
        meta = data["metadata"]
        mine = self.metadata()
        for key in ("algo", "obs_dim", "observation", "critic", "estimator", "gru"):
            if meta.get(key) != mine.get(key):
                raise CheckpointError(
                    f"cannot fine-tune from {path}: its {key} is {meta.get(key)!r}, this run's "
                    f"is {mine.get(key)!r}"
                )
        try:
            self.model.load_state_dict(data["model"])
        except RuntimeError as exc:  # same names, other layer sizes (mlp_dims, critic_dims)
            raise CheckpointError(
                f"cannot fine-tune from {path}: its model does not fit this run's: "
                f"{' '.join(str(exc).split())[:300]}"
            ) from exc

    def export(self, out_dir: str | Path | None = None) -> Path:
        return export_policy(self.model, self.metadata(), out_dir or self.out / "policy")

    # ------------------------------------------------------------------ training
    def learn(self, max_iterations: int | None = None, progress: bool = True) -> None:
        """Train until the step, time or iteration budget is spent; Ctrl-C/SIGTERM save."""
        from tqdm import tqdm

        r = self.cfg.runner
        self.out.mkdir(parents=True, exist_ok=True)
        per_iter = r.num_envs * r.num_steps_per_env
        total_iters = max(0, (r.max_env_steps - self.env_steps) // per_iter)
        if max_iterations is not None:
            total_iters = min(total_iters, max_iterations)
        old_handler = signal.signal(signal.SIGTERM, _raise_interrupt)
        obs = self._tensor(self.env.reset())
        self.env.randomize_episode_progress()
        last_save = time.monotonic()
        bar = tqdm(total=total_iters, disable=not progress, dynamic_ncols=True)
        try:
            for _ in range(total_iters):
                if self.wall_s / 60.0 >= r.max_minutes:
                    break
                t0 = time.perf_counter()
                obs = self._rollout(obs)
                t1 = time.perf_counter()
                self.last_losses = self.update()
                t2 = time.perf_counter()
                self.iteration += 1
                self.env_steps += per_iter
                self.wall_s += t2 - t0
                row = self._log(t1 - t0, t2 - t1, per_iter)
                bar.update(1)
                bar.set_postfix(ret=f"{row.get('episode_return', float('nan')):.2f}",
                                err=f"{row['lin_vel_error_m_s']:.2f}",
                                sps=f"{row['steps_per_s']:.0f}")  # fmt: skip
                if time.monotonic() - last_save > 60.0 * r.save_interval_minutes:
                    self.save()
                    self.save(self.out / "checkpoints" / f"iter_{self.iteration:05d}.pt")
                    last_save = time.monotonic()
        except KeyboardInterrupt:
            bar.write("interrupted: saving checkpoint")
        finally:
            signal.signal(signal.SIGTERM, old_handler)
            bar.close()
            self.save()
            self.export()
            self._progress.close()

    def update(self) -> dict[str, float]:
        """PPO update with `update_threads` torch threads if no other process wants the cores."""
        r = self.cfg.runner
        others = self._other_load.cores()
        if others is None:  # no /proc: the load average (which also counts our own threads)
            idle = os.getloadavg()[0] < (os.cpu_count() or 1)
        else:
            idle = others < 0.5
        threads = r.update_threads if idle else r.torch_threads
        torch.set_num_threads(threads)
        try:
            return {**self.alg.update(), "update_threads": threads}
        finally:
            torch.set_num_threads(r.torch_threads)

    def _rollout(self, obs: torch.Tensor) -> torch.Tensor:
        r, env, model = self.cfg.runner, self.env, self.model
        self._update_curriculum()
        acc = EpisodeAccumulator()
        with torch.inference_mode():
            for _ in range(r.num_steps_per_env):
                model.normalizer.update(obs)
                actions = self.alg.act(
                    model.normalizer(obs), self._privileged(), self._estimator_targets()
                )
                # a device-resident env takes the actions where they are; a host env numpy
                on_device = env.arrays == "torch"
                obs, rew, term, trunc, info = env.step(
                    actions if on_device else actions.cpu().numpy()
                )
                obs = self._tensor(obs)
                if self._shaped:
                    shaped = training_reward(
                        info["reward_terms"], self._penalties, self.penalty_scale,
                        r.clip_reward_at_zero, term, r.termination_penalty,
                    )  # fmt: skip
                    # a diverged world scores exactly 0 in the env (and may carry NaN terms)
                    xp = array_namespace(shaped)
                    rew = xp.where(term & (rew == 0.0), 0.0, xp.nan_to_num(shaped, nan=0.0))
                self.alg.process_env_step(
                    self._tensor(rew).float(), self._tensor(term), self._tensor(trunc)
                )
                acc.add_step(rew, info)
            self.alg.compute_returns(model.normalizer(obs), self._privileged(update=False))
        self._episode_stats = acc.summary(self._episode_stats)
        return obs

    def _privileged(self, update: bool = True) -> torch.Tensor | None:
        """Normalized privileged critic input of the current state (None: shared critic)."""
        if not self.model.privileged_dim:
            return None
        p = self._tensor(self.env.privileged_observation())
        if update:
            self.model.privileged_normalizer.update(p)
        return self.model.privileged_normalizer(p)

    def _estimator_targets(self) -> torch.Tensor | None:
        if self.model.estimator is None:
            return None
        return self._tensor(self.env.estimator_targets())

    def _tensor(self, array: np.ndarray | torch.Tensor) -> torch.Tensor:
        """An env array (host numpy, or a tensor of a device-resident env) on the training
        device; no copy when it is already there.
        """
        return torch.as_tensor(array, device=self.device)

    def _update_curriculum(self) -> None:
        r = self.cfg.runner
        self.env.commands.scale = _ramp(
            r.command_scale_start, r.command_scale_ramp_env_steps, self.env_steps
        )
        self.penalty_scale = _ramp(
            r.penalty_scale_start, r.penalty_scale_ramp_env_steps, self.env_steps
        )

    # ------------------------------------------------------------------ logging
    def _log(self, collect_s: float, update_s: float, per_iter: int) -> dict[str, float]:
        row: dict[str, float] = {
            "iteration": self.iteration, "env_steps": self.env_steps,
            "wall_s": round(self.wall_s, 2), "steps_per_s": per_iter / (collect_s + update_s),
            "collect_s": collect_s, "update_s": update_s,
            "command_scale": float(self.env.commands.scale),
            "penalty_scale": self.penalty_scale,
        }  # fmt: skip
        row.update(self._episode_stats)
        row.update(self.last_losses)
        self._progress.write(row, self.env_steps)
        return row


def _ramp(start: float, ramp_env_steps: int, env_steps: int) -> float:
    """Linear schedule from `start` to 1.0 over `ramp_env_steps` samples (constant 1 if 0)."""
    if ramp_env_steps <= 0:
        return start
    return start + (1.0 - start) * min(1.0, env_steps / ramp_env_steps)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _np_state(rng: np.random.Generator) -> dict:
    """State of a numpy Generator, its 128-bit ints as strings (weights_only-safe types)."""
    s = rng.bit_generator.state
    return {
        "bit_generator": s["bit_generator"],
        "state": {k: str(v) for k, v in s["state"].items()},
        "has_uint32": int(s["has_uint32"]),
        "uinteger": int(s["uinteger"]),
    }


def _np_unstate(s: dict) -> dict:
    return {**s, "state": {k: int(v) for k, v in s["state"].items()}}
