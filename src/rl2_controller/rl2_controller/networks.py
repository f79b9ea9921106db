"""Shared actor-critic networks of the thesis (§3.4, Fig. 3.3): PPO, PPO-RNN-Hidden, -Concat.

One trunk serves both heads (the thesis's shared actor-critic): optional GRU -> MLP 256 -> 128
(ELU) -> Gaussian mean head and value head. The std is a state-independent parameter per action
dimension (rsl_rl's "scalar" std), so exploration is a global knob the entropy bonus controls.

  ppo             MLP sees the (normalized) observation.
  ppo-rnn-hidden  GRU(1 x 48); the MLP sees only the GRU output.
  ppo-rnn-concat  GRU(2 x 8); the MLP sees [GRU output, observation].

Feed-forward and recurrent models share one interface (`is_recurrent`, `reset(dones)`,
`get_hidden_state()`, `step`, `evaluate`), so the algorithm never branches on the model type.
The observation normalizer is part of the module: it is saved and exported with the weights.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import nn

from rl2_controller.normalizer import EmpiricalNormalizer, Identity
from rl2_controller.observation import PROPRIO_OBS_DIM

ALGOS: tuple[str, ...] = ("ppo", "ppo-rnn-hidden", "ppo-rnn-concat")

# (gru, obs (L, B, D), h0 (layers, B, H), episode_starts (L, B) | None) -> outputs (L, B, H)
SequenceGRU = Callable[[nn.GRU, torch.Tensor, torch.Tensor, "torch.Tensor | None"], torch.Tensor]


@dataclass(frozen=True)
class ModelConfig:
    """Architecture; the GRU defaults per algorithm are thesis Table 3.5 (see `default_model`)."""

    algo: str = "ppo-rnn-concat"
    mlp_dims: tuple[int, ...] = (256, 128)
    activation: str = "elu"
    gru_layers: int = 2
    gru_hidden_size: int = 8
    seq_len: int = 128  # truncated-BPTT window of the update
    rl2_carry_hidden: bool = True  # RL²: keep the GRU state across episode boundaries
    init_noise_std: float = 1.0
    obs_normalization: bool = True
    # PPO-Sensor: also normalize the 187 height-scan dims (False: pass them raw, as IsaacLab).
    normalize_height_scan: bool = False

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {ALGOS}, got {self.algo!r}")
        if self.activation not in _ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(_ACTIVATIONS)}")

    @property
    def is_recurrent(self) -> bool:
        return self.algo != "ppo"

    def gru_dict(self) -> dict | None:
        if not self.is_recurrent:
            return None
        return {
            "layers": self.gru_layers,
            "hidden_size": self.gru_hidden_size,
            "seq_len": self.seq_len,
        }


_ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}
_GRU_DEFAULTS = {"ppo": (1, 1, 1), "ppo-rnn-hidden": (1, 48, 64), "ppo-rnn-concat": (2, 8, 128)}


def default_model(algo: str, **overrides: object) -> ModelConfig:
    """ModelConfig with the thesis GRU layers, hidden size and sequence length of `algo`."""
    layers, hidden, seq_len = _GRU_DEFAULTS[algo]
    base = {"algo": algo, "gru_layers": layers, "gru_hidden_size": hidden, "seq_len": seq_len}
    return ModelConfig(**{**base, **overrides})


def _mlp(in_dim: int, dims: tuple[int, ...], activation: str) -> nn.Sequential:
    layers: list[nn.Module] = []
    for d in dims:
        lin = nn.Linear(in_dim, d)
        nn.init.orthogonal_(lin.weight, math.sqrt(2))
        nn.init.zeros_(lin.bias)
        layers += [lin, _ACTIVATIONS[activation]()]
        in_dim = d
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    """Gaussian policy and value function on one trunk.

    Args:
        obs_dim: observation size (48 for the blind task).
        action_dim: action size (12).
        cfg: architecture.
        num_envs: batch size of the rollout hidden state kept inside the module.

    """

    def __init__(self, obs_dim: int, action_dim: int, cfg: ModelConfig, num_envs: int = 1) -> None:
        super().__init__()
        self.cfg, self.obs_dim, self.action_dim = cfg, obs_dim, action_dim
        self.is_recurrent = cfg.is_recurrent
        self.concat = cfg.algo == "ppo-rnn-concat"
        raw_from = None
        if obs_dim > PROPRIO_OBS_DIM and not cfg.normalize_height_scan:
            raw_from = PROPRIO_OBS_DIM  # the height scan follows the 48 proprioceptive dims
        normalizer = EmpiricalNormalizer(obs_dim, raw_from=raw_from)
        self.normalizer = normalizer if cfg.obs_normalization else Identity()
        if self.is_recurrent:
            self.memory: nn.GRU | None = nn.GRU(obs_dim, cfg.gru_hidden_size, cfg.gru_layers)
            mlp_in = cfg.gru_hidden_size + (obs_dim if self.concat else 0)
        else:
            self.memory = None
            mlp_in = obs_dim
        self.mlp_in_dim = mlp_in
        self.trunk = _mlp(mlp_in, cfg.mlp_dims, cfg.activation)
        self.mean_head = nn.Linear(cfg.mlp_dims[-1], action_dim)
        self.value_head = nn.Linear(cfg.mlp_dims[-1], 1)
        nn.init.orthogonal_(self.mean_head.weight, 0.01)  # near-zero first actions: stand still
        nn.init.zeros_(self.mean_head.bias)
        nn.init.orthogonal_(self.value_head.weight, 1.0)
        nn.init.zeros_(self.value_head.bias)
        self.log_std = nn.Parameter(torch.full((action_dim,), math.log(cfg.init_noise_std)))
        self.hidden: torch.Tensor | None = None
        self.resize_hidden(num_envs)

    # ------------------------------------------------------------------ hidden-state interface
    def hidden_shape(self, batch: int) -> tuple[int, int, int]:
        if not self.is_recurrent:
            return (1, batch, 1)
        return (self.cfg.gru_layers, batch, self.cfg.gru_hidden_size)

    def resize_hidden(self, num_envs: int) -> None:
        """Zero rollout state for `num_envs` envs (None for the MLP)."""
        self.hidden = torch.zeros(self.hidden_shape(num_envs)) if self.is_recurrent else None

    def reset(self, dones: torch.Tensor | None = None) -> None:
        """Zero the state of envs with dones == True (all envs if None); MLP: no-op."""
        if self.hidden is None:
            return
        if dones is None:
            self.hidden.zero_()
        else:
            self.hidden[:, dones.bool(), :] = 0.0

    def get_hidden_state(self) -> torch.Tensor | None:
        """(layers, N, hidden) state that the next `step` will consume, or None."""
        return self.hidden

    def set_hidden_state(self, hidden: torch.Tensor | None) -> None:
        self.hidden = None if hidden is None else hidden.clone()

    # ------------------------------------------------------------------ forward passes
    @property
    def std(self) -> torch.Tensor:
        return self.log_std.exp()

    def _heads(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.trunk(features)
        return self.mean_head(x), self.value_head(x).squeeze(-1)

    def _mlp_input(self, gru_out: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        return torch.cat([gru_out, obs], dim=-1) if self.concat else gru_out

    def step(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rollout step on normalized obs (N, D): (mean (N, A), value (N,)); advances the state."""
        if self.memory is None:
            return self._heads(obs)
        out, self.hidden = self.memory(obs.unsqueeze(0), self.hidden)
        return self._heads(self._mlp_input(out.squeeze(0), obs))

    def peek_value(self, obs: torch.Tensor) -> torch.Tensor:
        """Value (N,) of normalized obs from the current state without advancing it."""
        if self.memory is None:
            return self._heads(obs)[1]
        out, _ = self.memory(obs.unsqueeze(0), self.hidden)
        return self._heads(self._mlp_input(out.squeeze(0), obs))[1]

    def evaluate(
        self,
        obs: torch.Tensor,
        hidden: torch.Tensor | None = None,
        episode_starts: torch.Tensor | None = None,
        sequence_gru: SequenceGRU | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Update-time forward pass (with gradients).

        Args:
            obs: MLP: (B, D); recurrent: (L, B, D) sequences of normalized observations.
            hidden: (layers, B, H) state at each sequence's first step (recurrent only).
            episode_starts: (L, B) 1.0 where a new episode begins; if given, the state is
                zeroed there (per-episode-reset variant). None = RL² carry-over: one GRU call.
            sequence_gru: optional faster implementation of the same GRU over the window,
                called as `sequence_gru(self.memory, obs, hidden, episode_starts)` (training
                passes its compiled one); None = nn.GRU.

        Returns:
            mean (..., A) and value (...) with the leading dims of `obs`.

        """
        if self.memory is None:
            return self._heads(obs)
        if sequence_gru is not None:
            out = sequence_gru(self.memory, obs, hidden, episode_starts)
        elif episode_starts is None:
            out, _ = self.memory(obs, hidden)
        else:
            outs, h = [], hidden
            for t in range(obs.shape[0]):
                if t > 0:  # step 0's stored state was already zeroed in the rollout
                    h = h * (1.0 - episode_starts[t]).view(1, -1, 1)
                o, h = self.memory(obs[t : t + 1], h)
                outs.append(o)
            out = torch.cat(outs, 0)
        return self._heads(self._mlp_input(out, obs))


def build_actor_critic(
    cfg: ModelConfig, obs_dim: int, action_dim: int, num_envs: int = 1
) -> ActorCritic:
    return ActorCritic(obs_dim, action_dim, cfg, num_envs)
