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

import csv
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rl2_controller.checkpoint import (
    CheckpointError,
    load_checkpoint,
    policy_metadata,
    save_checkpoint,
)
from rl2_controller.export import export_policy
from rl2_controller.networks import ActorCritic, ModelConfig
from training.config import to_dict
from training.locomotion_env import EnvConfig, LocomotionEnv
from training.ppo import PPO, PPOConfig
from training.storage import RolloutStorage


@dataclass(frozen=True)
class RunnerConfig:
    num_envs: int = 512
    num_steps_per_env: int = 128  # >= and a multiple of the GRU sequence length
    max_env_steps: int = 60_000_000  # total samples (num_envs x steps)
    max_minutes: float = 80.0  # wall-clock budget; the run checkpoints and stops after it
    save_interval_minutes: float = 5.0
    seed: int = 0
    torch_threads: int = 1  # rollout: small matmuls between MuJoCo steps
    # The update runs while MuJoCo's threads sleep, so it may use more cores, but only while the
    # machine is not oversubscribed (1-min load < cores): 2 threads thrash next to other jobs.
    update_threads: int = 2
    # Command-range curriculum: scale grows linearly from `start` to 1 over `ramp_env_steps`.
    command_scale_start: float = 1.0
    command_scale_ramp_env_steps: int = 0
    # Training-reward shaping (the env and the logs stay on the thesis scale):
    # r = sum(terms with weight > 0) + k * sum(terms with weight < 0), k ramping from
    # `penalty_scale_start` to 1 over `penalty_scale_ramp_env_steps`; then max(r, 0) if
    # `clip_reward_at_zero` (legged_gym's only_positive_rewards, applied after the scaling).
    penalty_scale_start: float = 1.0
    penalty_scale_ramp_env_steps: int = 0
    clip_reward_at_zero: bool = False


@dataclass(frozen=True)
class TrainConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    runner: RunnerConfig = field(default_factory=RunnerConfig)


LOG_FIELDS = (
    "iteration", "env_steps", "wall_s", "steps_per_s", "collect_s", "update_s",
    "episode_return", "episode_length_s", "fall_rate", "episodes", "lin_vel_error_m_s",
    "ang_vel_error_rad_s", "train_reward_per_step", "value_loss", "surrogate_loss",
    "entropy", "kl", "learning_rate", "action_std", "command_scale", "penalty_scale",
    "estimator_loss", "estimator_mu_abs_err", "estimator_vel_abs_err",
)  # fmt: skip


class Runner:
    """Train one policy into `out_dir` (config.yaml, progress.csv, tb/, checkpoints/, policy/).

    Args:
        cfg: full training config.
        out_dir: run directory.
        actuator: the actuator model instance for the env (None = ideal PD).
        actuator_name: recorded in checkpoint metadata ("ideal_pd" or "learned").

    """

    def __init__(
        self,
        cfg: TrainConfig,
        out_dir: str | Path,
        actuator: Any = None,
        actuator_name: str = "ideal_pd",
    ) -> None:
        self.cfg, self.out = cfg, Path(out_dir)
        self.actuator_name = actuator_name
        r = cfg.runner
        if cfg.model.is_recurrent and r.num_steps_per_env % cfg.model.seq_len:
            raise ValueError(
                f"num_steps_per_env {r.num_steps_per_env} must be a multiple of seq_len "
                f"{cfg.model.seq_len}"
            )
        torch.set_num_threads(r.torch_threads)
        torch.manual_seed(r.seed)
        self.env = LocomotionEnv(cfg.env, r.num_envs, actuator=actuator, seed=r.seed)
        self.model = ActorCritic(
            self.env.obs_dim, self.env.action_dim, cfg.model, r.num_envs,
            privileged_dim=self.env.privileged_dim, estimator_dim=self.env.estimator_dim,
        )  # fmt: skip
        hidden = self.model.hidden_shape(r.num_envs)
        storage = RolloutStorage(
            r.num_steps_per_env, r.num_envs, self.env.obs_dim, self.env.action_dim,
            (hidden[0], hidden[2]) if self.model.is_recurrent else None,
            privileged_dim=self.model.privileged_dim,
            estimator_dim=self.env.estimator_dim if self.model.estimator is not None else 0,
        )  # fmt: skip
        self.alg = PPO(self.model, storage, cfg.ppo)
        self.iteration, self.env_steps, self.wall_s = 0, 0, 0.0
        self.last_losses: dict[str, float] = {}
        self._episode_stats: dict[str, float] = {}
        self._writer = None
        self._other_load = OtherProcessesLoad()
        self.penalty_scale = 1.0
        weights = cfg.env.reward_weights.as_dict()
        self._penalties = {k for k, w in weights.items() if w < 0}
        rr = cfg.runner
        self._shaped = rr.clip_reward_at_zero or rr.penalty_scale_start != 1.0
        if self._shaped and cfg.env.only_positive_rewards:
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
            hidden=h.clone() if h is not None else torch.zeros(0),
            terrain_level=torch.from_numpy(self.env.terrain_level.copy()),
            rng={"torch": torch.get_rng_state(), "numpy_env": _np_state(self.env.rng)},
        )  # fmt: skip

    def load(self, path: str | Path) -> None:
        data = load_checkpoint(path)
        meta = data["metadata"]
        if meta["algo"] != self.cfg.model.algo:
            raise CheckpointError(
                f"{path}: checkpoint algo {meta['algo']} != configured {self.cfg.model.algo}"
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
            self.model.set_hidden_state(data["hidden"])
        if "terrain_level" in data:  # checkpoints before it was saved restart at initial levels
            levels = data["terrain_level"].numpy()
            try:
                self.env.set_terrain_levels(levels)
            except ValueError as exc:
                raise CheckpointError(f"{path} does not fit this terrain: {exc}") from exc
        torch.set_rng_state(data["rng"]["torch"])
        self.env.rng.bit_generator.state = _np_unstate(data["rng"]["numpy_env"])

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
        obs = torch.from_numpy(self.env.reset())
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
            if self._writer is not None:
                self._writer.close()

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
        acc = _EpisodeAccumulator()
        with torch.inference_mode():
            for _ in range(r.num_steps_per_env):
                model.normalizer.update(obs)
                actions = self.alg.act(
                    model.normalizer(obs), self._privileged(), self._estimator_targets()
                )
                obs_np, rew, term, trunc, info = env.step(actions.numpy())
                obs = torch.from_numpy(obs_np)
                if self._shaped:
                    # a diverged world scores exactly 0 in the env (and may carry NaN terms)
                    shaped = np.nan_to_num(self._training_reward(info), nan=0.0)
                    rew = np.where(term & (rew == 0.0), 0.0, shaped)
                self.alg.process_env_step(
                    torch.from_numpy(rew).float(), torch.from_numpy(term), torch.from_numpy(trunc)
                )
                acc.add_step(rew, info)
            self.alg.compute_returns(model.normalizer(obs), self._privileged(update=False))
        self._episode_stats = acc.summary(self._episode_stats)
        return obs

    def _privileged(self, update: bool = True) -> torch.Tensor | None:
        """Normalized privileged critic input of the current state (None: shared critic)."""
        if not self.model.privileged_dim:
            return None
        p = torch.from_numpy(self.env.privileged_observation())
        if update:
            self.model.privileged_normalizer.update(p)
        return self.model.privileged_normalizer(p)

    def _estimator_targets(self) -> torch.Tensor | None:
        if self.model.estimator is None:
            return None
        return torch.from_numpy(self.env.estimator_targets())

    def _update_curriculum(self) -> None:
        r = self.cfg.runner
        self.env.commands.scale = _ramp(
            r.command_scale_start, r.command_scale_ramp_env_steps, self.env_steps
        )
        self.penalty_scale = _ramp(
            r.penalty_scale_start, r.penalty_scale_ramp_env_steps, self.env_steps
        )

    def _training_reward(self, info: dict) -> np.ndarray:
        """Shaped reward (N,) from the env's per-term values (already x weight x dt)."""
        bonus = sum(v for k, v in info["reward_terms"].items() if k not in self._penalties)
        penalty = sum(v for k, v in info["reward_terms"].items() if k in self._penalties)
        reward = bonus + self.penalty_scale * penalty
        return np.maximum(reward, 0.0) if self.cfg.runner.clip_reward_at_zero else reward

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
        path = self.out / "progress.csv"
        # Fixed schema (an iteration without finished episodes still writes every column).
        terms = sorted(f"term/{k}" for k in self.cfg.env.reward_weights.as_dict())
        fields = [*LOG_FIELDS, "episode_lin_vel_error_m_s", *terms]
        new = not path.exists()
        if not new:  # a resumed run keeps the columns its file was started with
            with path.open(newline="") as f:
                fields = next(csv.reader(f), fields)
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: row.get(k, "") for k in fields})
        writer = self._tb()
        if writer is not None:
            for k, v in row.items():
                if k != "iteration" and isinstance(v, (int, float)) and np.isfinite(v):
                    writer.add_scalar(_tb_name(k), v, self.env_steps)
        return row

    def _tb(self):  # noqa: ANN202 - optional dependency
        if self._writer is None:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self._writer = SummaryWriter(str(self.out / "tb"))
            except ImportError:
                self._writer = False
        return self._writer or None


class _EpisodeAccumulator:
    """Per-iteration statistics of finished episodes and of every step."""

    def __init__(self) -> None:
        self.returns: list[np.ndarray] = []
        self.lengths: list[np.ndarray] = []
        self.fell: list[np.ndarray] = []
        self.ep_err: list[np.ndarray] = []
        self.terms: dict[str, list[np.ndarray]] = {}
        self.step_reward = self.lin_err = self.ang_err = 0.0
        self.n_steps = 0

    def add_step(self, reward: np.ndarray, info: dict) -> None:
        self.step_reward += float(reward.mean())
        self.lin_err += float(info["lin_vel_error_m_s"].mean())
        self.ang_err += float(info["ang_vel_error_rad_s"].mean())
        self.n_steps += 1
        ep = info.get("episode")
        if ep is not None:
            self.returns.append(ep["return"])
            self.lengths.append(ep["length_steps"])
            self.fell.append(ep["fell"])
            self.ep_err.append(ep["lin_vel_error_m_s"])
            for k, v in ep["terms"].items():
                self.terms.setdefault(k, []).append(v)

    def summary(self, previous: dict[str, float]) -> dict[str, float]:
        from anymal_sim.constants import POLICY_DT_S

        n = max(self.n_steps, 1)
        out = {
            "train_reward_per_step": self.step_reward / n,
            "lin_vel_error_m_s": self.lin_err / n,
            "ang_vel_error_rad_s": self.ang_err / n,
        }
        if not self.returns:  # no episode ended: repeat the last episode stats
            keep = {k: v for k, v in previous.items() if k not in out}
            return {**keep, **out, "episodes": 0}
        lengths = np.concatenate(self.lengths)
        out.update(
            episode_return=float(np.concatenate(self.returns).mean()),
            episode_length_s=float(lengths.mean() * POLICY_DT_S),
            fall_rate=float(np.concatenate(self.fell).mean()),
            episodes=int(lengths.size),
            episode_lin_vel_error_m_s=float(np.concatenate(self.ep_err).mean()),
        )
        for k, v in self.terms.items():
            out[f"term/{k}"] = float(np.concatenate(v).mean())
        return out


class OtherProcessesLoad:
    """CPU cores that other processes used since the previous call (Linux /proc/stat).

    Why not the load average: it counts this run's own MuJoCo threads, which keep it near the
    core count during every rollout, so the update would never get its second thread.
    """

    def __init__(self) -> None:
        self._last = self._sample()

    @staticmethod
    def _sample() -> tuple[float, float, float] | None:
        """(wall s, busy CPU s of the whole machine, CPU s of this process) or None."""
        try:
            with open("/proc/stat") as f:
                ticks = [int(x) for x in f.readline().split()[1:9]]
        except (OSError, ValueError):
            return None
        # user nice system idle iowait irq softirq steal: busy = all but idle and iowait
        busy_s = (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")
        own = os.times()
        return time.monotonic(), busy_s, own.user + own.system

    def cores(self) -> float | None:
        now = self._sample()
        last, self._last = self._last, now
        if now is None or last is None or now[0] <= last[0]:
            return None
        return max(0.0, ((now[1] - last[1]) - (now[2] - last[2])) / (now[0] - last[0]))


def truncate_progress(path: Path, last_iteration: int) -> int:
    """Drop the rows of progress.csv logged after `last_iteration`; return how many.

    Why: a run killed (kill -9, power loss) after logging iteration k but before checkpointing
    it resumes from an earlier checkpoint and logs k again, so the curve would hold the same
    iteration twice (rows 1, 2, 3, 4, 4, 5) with two different values. The checkpoint is the
    truth: the rows after it describe training that was lost. Rewritten atomically.
    """
    if not path.is_file():
        return 0
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return 0
    col = rows[0].index("iteration") if "iteration" in rows[0] else 0
    keep = [rows[0]]
    for row in rows[1:]:
        try:
            if int(float(row[col])) <= last_iteration:
                keep.append(row)
        except (ValueError, IndexError):  # a torn last line of the killed process
            pass
    dropped = len(rows) - len(keep)
    if dropped:
        tmp = path.with_name(f".{path.name}.tmp")
        with tmp.open("w", newline="") as f:
            csv.writer(f).writerows(keep)
        os.replace(tmp, path)
    return dropped


def _ramp(start: float, ramp_env_steps: int, env_steps: int) -> float:
    """Linear schedule from `start` to 1.0 over `ramp_env_steps` samples (constant 1 if 0)."""
    if ramp_env_steps <= 0:
        return start
    return start + (1.0 - start) * min(1.0, env_steps / ramp_env_steps)


def _tb_name(key: str) -> str:
    if key.startswith("term/"):
        return "reward/" + key[5:]
    if key.startswith("estimator_"):
        return "estimator/" + key[len("estimator_") :]
    group = "loss" if key in ("value_loss", "surrogate_loss", "entropy", "kl") else "train"
    return f"{group}/{key}"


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
