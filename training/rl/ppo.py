"""PPO (clipped surrogate, clipped value loss, adaptive KL learning rate), rsl_rl-style.

The algorithm is written once for both model kinds: the model's `step`/`evaluate` interface
hides the GRU, and the storage's mini-batch generator is the only place the paths differ.
RL² carry-over is a model switch (`rl2_carry_hidden`): when on, `process_env_step` does not
zero the GRU state of envs whose episode ended, and the update replays windows without resets.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import torch
from torch import nn

from rl2_controller.networks import ActorCritic
from training.rl.fused_gru import fused_gru
from training.rl.storage import RolloutStorage


@dataclass(frozen=True)
class PPOConfig:
    """Defaults: rsl_rl's PPO config of IsaacLab's ANYmal C rough-terrain task."""

    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.005
    learning_rate: float = 1.0e-3
    schedule: str = "adaptive"  # "adaptive" (KL-driven) or "fixed"
    desired_kl: float = 0.01
    max_grad_norm: float = 1.0
    use_clipped_value_loss: bool = True
    # GRU windows of the update through training/rl/fused_gru.py (nn.GRU's math, compiled time
    # loop); False = nn.GRU. Same gradients to float32 rounding, 1.5-5x faster on CPU.
    fused_gru: bool = True
    # Weight of the ground estimator's supervised loss, mean squared error of (μ, base
    # velocity) (Ji et al. 2022's concurrent estimator); used only by models with an estimator.
    estimator_loss_coef: float = 1.0
    # Per-output weights of that MSE, in ESTIMATOR_OUTPUTS order (μ, v_x, v_y, v_z). μ counts
    # 10x: under RR its variance (~0.06) is about a tenth of the commanded velocity's, so equal
    # weights would let the velocity error decide what the memory keeps.
    estimator_loss_weights: tuple[float, ...] = (10.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.schedule not in ("adaptive", "fixed"):
            raise ValueError(f"schedule must be 'adaptive' or 'fixed', got {self.schedule!r}")
        if not (self.estimator_loss_coef >= 0.0 and math.isfinite(self.estimator_loss_coef)):
            raise ValueError(f"estimator_loss_coef must be >= 0, got {self.estimator_loss_coef}")
        if not all(w >= 0.0 and math.isfinite(w) for w in self.estimator_loss_weights):
            raise ValueError(f"estimator_loss_weights must be >= 0: {self.estimator_loss_weights}")


class PPO:
    """Acting, transition bookkeeping and the PPO update for one ActorCritic.

    Args:
        model: the shared actor-critic (holds the rollout GRU state).
        storage: rollout storage sized for the runner's rollout.
        cfg: hyper-parameters.

    """

    def __init__(self, model: ActorCritic, storage: RolloutStorage, cfg: PPOConfig) -> None:
        self.model, self.storage, self.cfg = model, storage, cfg
        self.learning_rate = cfg.learning_rate
        self.optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
        self.carry_hidden = model.cfg.rl2_carry_hidden
        self._t: dict[str, torch.Tensor | None] = {}
        # the first step starts an episode
        self._next_episode_starts = torch.ones(storage.num_envs, device=storage.device)
        # the compiled GRU loop is CPU code (numba); on a GPU the update uses nn.GRU (cuDNN)
        fused = cfg.fused_gru and model.is_recurrent and storage.device.type == "cpu"
        self._sequence_gru = fused_gru if fused else None

    # ------------------------------------------------------------------ rollout
    def act(
        self,
        obs: torch.Tensor,
        privileged: torch.Tensor | None = None,
        estimator_targets: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Sample actions (N, A) for normalized obs (N, D); remembers the transition.

        `privileged` (normalized, N x P) feeds the asymmetric critic; `estimator_targets`
        (N x K) are stored for the estimator's supervised loss.
        """
        h = self.model.get_hidden_state()
        hidden = None if h is None else h.clone()  # the state fed into this step
        mean, value = self.model.step(obs, privileged)
        std = self.model.std.expand_as(mean)
        actions = mean + std * torch.randn_like(mean)
        self._t = {
            "obs": obs, "actions": actions, "mu": mean, "sigma": std, "values": value,
            "log_probs": _log_prob(actions, mean, std), "hidden": hidden,
            "privileged": privileged, "estimator_targets": estimator_targets,
        }  # fmt: skip
        return actions

    def process_env_step(
        self, rewards: torch.Tensor, terminated: torch.Tensor, truncated: torch.Tensor
    ) -> None:
        """Store the transition; bootstrap time-outs; reset GRU states unless RL² carry-over."""
        t = self._t
        # A time-out is not a failure: credit the value the episode would have gone on to earn.
        rewards = rewards + self.cfg.gamma * t["values"] * truncated.float()
        dones = (terminated | truncated).float()
        self.storage.add(
            t["obs"], t["actions"], t["log_probs"], t["mu"], t["sigma"], t["values"],
            rewards, dones, self._next_episode_starts, t["hidden"], t["privileged"],
            t["estimator_targets"],
        )  # fmt: skip
        self._next_episode_starts = dones
        if not self.carry_hidden:
            self.model.reset(dones.bool())

    def compute_returns(
        self, last_obs: torch.Tensor, last_privileged: torch.Tensor | None = None
    ) -> None:
        last_values = self.model.peek_value(last_obs, last_privileged)
        self.storage.compute_returns(last_values, self.cfg.gamma, self.cfg.lam)

    # ------------------------------------------------------------------ update
    def _mini_batches(self) -> Iterator[dict[str, torch.Tensor]]:
        c, s = self.cfg, self.storage
        if self.model.is_recurrent:
            return s.recurrent_mini_batch_generator(
                c.num_mini_batches, c.num_learning_epochs, self.model.cfg.seq_len,
                with_episode_starts=not self.carry_hidden,
            )  # fmt: skip
        return s.mini_batch_generator(c.num_mini_batches, c.num_learning_epochs)

    def update(self) -> dict[str, float]:
        """Epochs x mini-batches of gradient steps; returns mean losses and diagnostics."""
        c = self.cfg
        sums = {"value_loss": 0.0, "surrogate_loss": 0.0, "entropy": 0.0, "kl": 0.0}
        if self.model.estimator is not None:
            sums.update(estimator_loss=0.0, estimator_mu_abs_err=0.0, estimator_vel_abs_err=0.0)
        n = 0
        for batch in self._mini_batches():
            mean, value, estimate = self.model.evaluate(
                batch["obs"], batch.get("hidden"), batch.get("episode_starts"),
                self._sequence_gru, batch.get("privileged"),
            )  # fmt: skip
            std = self.model.std.expand_as(mean)
            log_prob = _log_prob(batch["actions"], mean, std)
            entropy = _entropy(self.model.log_std).expand_as(log_prob)
            kl = self._adapt_learning_rate(batch["mu"], batch["sigma"], mean, std)

            # Clipped surrogate: max(-A r, -A clip(r, 1 ± ε))
            adv = batch["advantages"]
            ratio = torch.exp(log_prob - batch["log_probs"])
            surrogate = torch.max(
                -adv * ratio, -adv * torch.clamp(ratio, 1 - c.clip_param, 1 + c.clip_param)
            ).mean()
            # Value loss, optionally clipped around the rollout-time value.
            returns, old_v = batch["returns"], batch["values"]
            if c.use_clipped_value_loss:
                v_clipped = old_v + (value - old_v).clamp(-c.clip_param, c.clip_param)
                value_loss = torch.max((value - returns) ** 2, (v_clipped - returns) ** 2).mean()
            else:
                value_loss = ((value - returns) ** 2).mean()
            loss = surrogate + c.value_loss_coef * value_loss - c.entropy_coef * entropy.mean()
            if estimate is not None:
                # Supervised ground estimator: MSE to the true (μ, base velocity).
                error = estimate - batch["estimator_targets"]
                weights = torch.tensor(
                    c.estimator_loss_weights, dtype=error.dtype, device=error.device
                )
                estimator_loss = (weights * error**2).mean()
                loss = loss + c.estimator_loss_coef * estimator_loss
                with torch.no_grad():
                    sums["estimator_loss"] += estimator_loss.item()
                    sums["estimator_mu_abs_err"] += error[..., 0].abs().mean().item()
                    sums["estimator_vel_abs_err"] += error[..., 1:].abs().mean().item()

            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(self.model.parameters(), c.max_grad_norm)
            self.optimizer.step()

            sums["value_loss"] += value_loss.item()
            sums["surrogate_loss"] += surrogate.item()
            sums["entropy"] += entropy.mean().item()
            sums["kl"] += kl
            n += 1
        self.storage.clear()
        out = {k: v / max(n, 1) for k, v in sums.items()}
        out["learning_rate"] = self.learning_rate
        out["action_std"] = self.model.std.mean().item()
        return out

    def _adapt_learning_rate(
        self, old_mu: torch.Tensor, old_sigma: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor
    ) -> float:
        """rsl_rl's rule on the analytic KL(old || new) of the diagonal Gaussians."""
        with torch.no_grad():
            kl = torch.sum(
                torch.log(sigma / old_sigma)
                + (old_sigma**2 + (old_mu - mu) ** 2) / (2.0 * sigma**2)
                - 0.5,
                dim=-1,
            ).mean()
            kl_value = kl.item()
        if self.cfg.schedule == "adaptive":
            if kl_value > 2.0 * self.cfg.desired_kl:
                self.learning_rate = max(1e-5, self.learning_rate / 1.5)
            elif 0.0 < kl_value < self.cfg.desired_kl / 2.0:
                self.learning_rate = min(1e-2, self.learning_rate * 1.5)
            for group in self.optimizer.param_groups:
                group["lr"] = self.learning_rate
        return kl_value

    # ------------------------------------------------------------------ state for checkpoints
    def state_dict(self) -> dict:
        return {
            "optimizer": self.optimizer.state_dict(),
            "learning_rate": self.learning_rate,
            "next_episode_starts": self._next_episode_starts.clone(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
        self.learning_rate = float(state["learning_rate"])
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
        self._next_episode_starts = state["next_episode_starts"].to(self.storage.device).clone()


_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _log_prob(x: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """Sum over action dims of the diagonal-Gaussian log density: (..., A) -> (...)."""
    return (-((x - mean) ** 2) / (2.0 * std**2) - torch.log(std) - _LOG_SQRT_2PI).sum(-1)


def _entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of the diagonal Gaussian (state-independent std): scalar."""
    return (0.5 + _LOG_SQRT_2PI + log_std).sum()
