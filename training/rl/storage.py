"""Rollout storage: T steps x N envs of transitions, GAE, and the two mini-batch paths.

Every transition stores the GRU state that was fed into that step (rsl_rl convention), so a
sequence can be replayed from any start. The recurrent path cuts the rollout into
non-overlapping windows of `seq_len` steps per env (truncated BPTT) and hands the model whole
(L, B, .) sequences; with RL² carry-over there is no reset inside a window, so the model runs one
GRU call over it. For the per-episode-reset variant it also hands the episode-start flags.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator

import torch


class RolloutStorage:
    """Preallocated (T, N, ...) tensors of one rollout.

    Args:
        num_steps: T, steps per env per rollout.
        num_envs: N.
        obs_dim: observation size (stored normalized, as the network saw it).
        action_dim: action size.
        hidden_shape: (layers, hidden) of the GRU state, or None for the MLP.
        privileged_dim: size of the critic's privileged vector (0: none stored).
        estimator_dim: size of the ground estimator's targets (0: none stored).
        device: where every tensor lives (the training device).

    """

    def __init__(
        self,
        num_steps: int,
        num_envs: int,
        obs_dim: int,
        action_dim: int,
        hidden_shape: tuple[int, int] | None = None,
        privileged_dim: int = 0,
        estimator_dim: int = 0,
        device: torch.device | str = "cpu",
    ) -> None:
        T, N = num_steps, num_envs
        self.num_steps, self.num_envs = T, N
        self.device = torch.device(device)
        zeros = functools.partial(torch.zeros, device=self.device)
        self.obs = zeros(T, N, obs_dim)
        self.actions = zeros(T, N, action_dim)
        self.log_probs = zeros(T, N)
        self.mu = zeros(T, N, action_dim)
        self.sigma = zeros(T, N, action_dim)
        self.values = zeros(T, N)
        self.rewards = zeros(T, N)
        self.dones = zeros(T, N)  # episode ended after step t (terminated or truncated)
        self.episode_starts = zeros(T, N)  # step t is the first step of an episode
        self.returns = zeros(T, N)
        self.advantages = zeros(T, N)
        # (T, layers, N, hidden): state fed into step t
        self.hidden = zeros(T, hidden_shape[0], N, hidden_shape[1]) if hidden_shape else None
        # stored normalized, as the critic saw it / raw targets of the supervised estimator
        self.privileged = zeros(T, N, privileged_dim) if privileged_dim else None
        self.estimator_targets = zeros(T, N, estimator_dim) if estimator_dim else None
        self.step = 0

    def add(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        log_probs: torch.Tensor,
        mu: torch.Tensor,
        sigma: torch.Tensor,
        values: torch.Tensor,
        rewards: torch.Tensor,
        dones: torch.Tensor,
        episode_starts: torch.Tensor,
        hidden: torch.Tensor | None,
        privileged: torch.Tensor | None = None,
        estimator_targets: torch.Tensor | None = None,
    ) -> None:
        if self.step >= self.num_steps:
            raise RuntimeError("rollout storage is full; call clear() after the update")
        t = self.step
        self.obs[t] = obs
        self.actions[t] = actions
        self.log_probs[t] = log_probs
        self.mu[t] = mu
        self.sigma[t] = sigma
        self.values[t] = values
        self.rewards[t] = rewards
        self.dones[t] = dones
        self.episode_starts[t] = episode_starts
        if self.hidden is not None and hidden is not None:
            self.hidden[t] = hidden
        for store, value, name in ((self.privileged, privileged, "privileged"),
                                   (self.estimator_targets, estimator_targets,
                                    "estimator_targets")):  # fmt: skip
            if store is not None:
                if value is None:
                    raise ValueError(f"this storage needs {name} with every transition")
                store[t] = value
        self.step += 1

    def clear(self) -> None:
        self.step = 0

    def compute_returns(self, last_values: torch.Tensor, gamma: float, lam: float) -> None:
        """GAE(γ, λ), cut at episode ends; advantages then normalized over the whole batch.

        delta_t = r_t + γ V(s_{t+1}) (1 - d_t) - V(s_t)
        A_t     = delta_t + γ λ (1 - d_t) A_{t+1}
        R_t     = A_t + V(s_t)                      (value target)
        Time-outs were already bootstrapped into r_t (r += γ V(s_t) at truncation).
        """
        advantage = torch.zeros_like(last_values)  # (N,)
        for t in reversed(range(self.num_steps)):
            next_values = last_values if t == self.num_steps - 1 else self.values[t + 1]
            not_done = 1.0 - self.dones[t]  # (N,)
            delta = self.rewards[t] + gamma * next_values * not_done - self.values[t]
            advantage = delta + gamma * lam * not_done * advantage
            self.advantages[t] = advantage
        # In place: this may run under inference mode, and the update needs normal tensors.
        self.returns.copy_(self.advantages + self.values)
        a = self.advantages
        self.advantages.copy_((a - a.mean()) / (a.std() + 1e-8))

    # ------------------------------------------------------------------ mini-batches
    def _fields(self) -> dict[str, torch.Tensor]:
        optional = {"privileged": self.privileged, "estimator_targets": self.estimator_targets}
        return {
            **{k: v for k, v in optional.items() if v is not None},
            "obs": self.obs,
            "actions": self.actions,
            "log_probs": self.log_probs,
            "mu": self.mu,
            "sigma": self.sigma,
            "values": self.values,
            "returns": self.returns,
            "advantages": self.advantages,
        }

    def mini_batch_generator(
        self, num_mini_batches: int, num_epochs: int, generator: torch.Generator | None = None
    ) -> Iterator[dict[str, torch.Tensor]]:
        """Feed-forward path: shuffled flat samples (B, ...)."""
        total = self.num_steps * self.num_envs
        size = total // num_mini_batches
        flat = {k: v.reshape(total, *v.shape[2:]) for k, v in self._fields().items()}
        for _ in range(num_epochs):
            perm = torch.randperm(total, generator=generator, device="cpu").to(self.device)
            for i in range(num_mini_batches):
                idx = perm[i * size : (i + 1) * size]
                yield {k: v[idx] for k, v in flat.items()}

    def recurrent_mini_batch_generator(
        self,
        num_mini_batches: int,
        num_epochs: int,
        seq_len: int,
        with_episode_starts: bool,
        generator: torch.Generator | None = None,
    ) -> Iterator[dict[str, torch.Tensor]]:
        """Recurrent path: shuffled windows (L, B_seq, ...) with their initial states.

        The rollout (T, N) is cut into T / L windows per env: (T, N, ...) -> (L, T/L * N, ...),
        window k of env n at column k * N + n. Its initial state is hidden[k * L][:, n].
        """
        T, N, L = self.num_steps, self.num_envs, seq_len
        if T % L:
            raise ValueError(f"rollout length {T} must be a multiple of seq_len {L}")
        K = T // L
        num_seq = K * N
        if num_seq < num_mini_batches:
            raise ValueError(f"{num_seq} sequences cannot fill {num_mini_batches} mini-batches")

        def windows(x: torch.Tensor) -> torch.Tensor:  # (T, N, ...) -> (L, K * N, ...)
            x = x.reshape(K, L, N, *x.shape[2:]).transpose(0, 1)
            return x.reshape(L, K * N, *x.shape[3:])

        seqs = {k: windows(v) for k, v in self._fields().items()}
        starts = windows(self.episode_starts)
        assert self.hidden is not None
        h0 = self.hidden[::L]  # (K, layers, N, H)
        h0 = h0.permute(1, 0, 2, 3).reshape(h0.shape[1], K * N, h0.shape[3])  # (layers, K*N, H)
        size = num_seq // num_mini_batches
        for _ in range(num_epochs):
            perm = torch.randperm(num_seq, generator=generator, device="cpu").to(self.device)
            for i in range(num_mini_batches):
                idx = perm[i * size : (i + 1) * size]
                batch = {k: v[:, idx] for k, v in seqs.items()}
                batch["hidden"] = h0[:, idx].contiguous()
                batch["episode_starts"] = starts[:, idx] if with_episode_starts else None
                yield batch
