"""Shared actor-critic networks of the thesis (§3.4, Fig. 3.3): PPO, PPO-RNN-Hidden, -Concat.

One trunk serves both heads (the thesis's shared actor-critic): optional GRU -> MLP 256 -> 128
(ELU) -> Gaussian mean head and value head. The std is a state-independent parameter per action
dimension (rsl_rl's "scalar" std), so exploration is a global knob the entropy bonus controls.

  ppo             MLP sees the (normalized) observation.
  ppo-rnn-hidden  GRU(1 x 48); the MLP sees only the GRU output.
  ppo-rnn-concat  GRU(2 x 8); the MLP sees [GRU output, observation].

Two additions for adaptation (docs/DECISIONS.md, "v2"):
  asymmetric_critic  the value comes from its own MLP on [observation, privileged vector]
                     (true friction, contact forces, slip, ...; rl2_controller.observation),
                     so the critic judges the ground the blind actor has to infer.
  estimator          a linear head trained with a supervised loss to predict the ground's μ
                     and the base velocity: on the GRU output (recurrent) or the last trunk
                     layer (PPO), so the memory is pushed to identify the ground.
Exports hold the actor (and the estimator) only.

Feed-forward and recurrent models share one interface (`is_recurrent`, `reset(dones)`,
`get_hidden_state()`, `step`, `evaluate`), so the algorithm never branches on the model type:
`RecurrentActorCritic` subclasses the MLP `ActorCritic` and overrides only the latent (the GRU
output), the trunk's input, the estimator's input and the hidden-state methods (rsl_rl's
RNNModel(MLPModel)). `make_actor_critic` picks the class from the config.
The observation normalizer is part of the module: it is saved and exported with the weights.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import nn

from rl2_controller.normalizer import EmpiricalNormalizer, Identity
from rl2_controller.observation import HEIGHT_SCAN_POINTS, PRIVILEGED_DIM, PROPRIO_OBS_DIM

ALGOS: tuple[str, ...] = ("ppo", "ppo-rnn-hidden", "ppo-rnn-concat")

# (gru, obs (L, B, D), h0 (layers, B, H), episode_starts (L, B) | None) -> outputs (L, B, H)
SequenceGRU = Callable[[nn.GRU, torch.Tensor, torch.Tensor, "torch.Tensor | None"], torch.Tensor]


@dataclass(frozen=True)
class ModelConfig:
    """The network; the GRU defaults per architecture are thesis Table 3.5 (`default_model`).

    `architecture` was called `algo` before; configs and checkpoints that still say `algo` are
    read through `upgrade_model_keys`.
    """

    architecture: str = "ppo-rnn-concat"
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
    # v2 (issue "adaptation that works"): privileged critic and supervised ground estimator.
    asymmetric_critic: bool = False
    critic_dims: tuple[int, ...] = (256, 128)
    estimator: bool = False

    def __post_init__(self) -> None:
        if self.architecture not in ALGOS:
            raise ValueError(f"architecture must be one of {ALGOS}, got {self.architecture!r}")
        if self.activation not in _ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(_ACTIVATIONS)}")

    @property
    def is_recurrent(self) -> bool:
        return self.architecture != "ppo"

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


_RENAMED_KEYS = {"algo": "architecture"}  # old ModelConfig key -> new


def upgrade_model_keys(data: dict) -> dict:
    """A ModelConfig dict (YAML, checkpoint, policy.json) with its old key names renamed."""
    out = dict(data)
    for old, new in _RENAMED_KEYS.items():
        if old in out:
            value = out.pop(old)
            if out.setdefault(new, value) != value:
                raise ValueError(f"model config sets both {old}={value!r} and {new}={out[new]!r}")
    return out


def default_model(architecture: str, **overrides: object) -> ModelConfig:
    """ModelConfig with the thesis GRU layers, hidden size and sequence length of
    `architecture`.
    """
    layers, hidden, seq_len = _GRU_DEFAULTS[architecture]
    base = {"architecture": architecture, "gru_layers": layers, "gru_hidden_size": hidden,
            "seq_len": seq_len}  # fmt: skip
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
    """Gaussian policy and value function on one MLP trunk (PPO); see RecurrentActorCritic.

    Args:
        obs_dim: observation size (48 or 45 for the blind task, +187 with the height scan).
        action_dim: action size (12).
        cfg: architecture.
        num_envs: batch size of the rollout hidden state kept inside the module.
        privileged_dim: size of the critic's privileged vector (asymmetric critic only).
        estimator_dim: number of estimator outputs (estimator only).

    """

    is_recurrent = False

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        cfg: ModelConfig,
        num_envs: int = 1,
        privileged_dim: int = 0,
        estimator_dim: int = 0,
    ) -> None:
        super().__init__()
        if cfg.is_recurrent != self.is_recurrent:
            raise ValueError(
                f"{type(self).__name__} cannot build {cfg.architecture!r}: use make_actor_critic"
            )
        self.cfg, self.obs_dim, self.action_dim = cfg, obs_dim, action_dim
        raw_from = None
        if obs_dim > PROPRIO_OBS_DIM and not cfg.normalize_height_scan:
            raw_from = obs_dim - HEIGHT_SCAN_POINTS  # the scan follows the proprioceptive dims
        normalizer = EmpiricalNormalizer(obs_dim, raw_from=raw_from)
        self.normalizer = normalizer if cfg.obs_normalization else Identity()
        # The memory (if any) is registered before the trunk: the parameter order is what the
        # optimizer state of a checkpoint is indexed by.
        self.trunk = _mlp(self._build_memory(), cfg.mlp_dims, cfg.activation)
        self.mean_head = nn.Linear(cfg.mlp_dims[-1], action_dim)
        nn.init.orthogonal_(self.mean_head.weight, 0.01)  # near-zero first actions: stand still
        nn.init.zeros_(self.mean_head.bias)
        self.privileged_dim = privileged_dim if cfg.asymmetric_critic else 0
        if cfg.asymmetric_critic:
            if privileged_dim <= 0:
                raise ValueError("an asymmetric critic needs privileged_dim > 0")
            raw = PRIVILEGED_DIM if privileged_dim > PRIVILEGED_DIM else None
            pnorm = EmpiricalNormalizer(privileged_dim, raw_from=raw)
            self.privileged_normalizer = pnorm if cfg.obs_normalization else Identity()
            self.critic: nn.Sequential | None = _mlp(
                obs_dim + privileged_dim, cfg.critic_dims, cfg.activation
            )
            value_head = nn.Linear(cfg.critic_dims[-1], 1)
            self.critic.append(value_head)
            self.value_head: nn.Linear | None = None
        else:
            self.critic = None
            value_head = self.value_head = nn.Linear(cfg.mlp_dims[-1], 1)
        nn.init.orthogonal_(value_head.weight, 1.0)
        nn.init.zeros_(value_head.bias)
        self.estimator: nn.Linear | None = None
        if cfg.estimator:
            if estimator_dim <= 0:
                raise ValueError("an estimator needs estimator_dim > 0")
            self.estimator = nn.Linear(self._estimator_in_dim(), estimator_dim)
        self.log_std = nn.Parameter(torch.full((action_dim,), math.log(cfg.init_noise_std)))
        self.hidden: torch.Tensor | None = None
        self.resize_hidden(num_envs)

    # ------------------------------------------------------------------ what a subclass changes
    def _build_memory(self) -> int:
        """Create the memory (none here); returns the trunk's input size."""
        return self.obs_dim

    def _estimator_in_dim(self) -> int:
        return self.cfg.mlp_dims[-1]

    def _latent(self, obs: torch.Tensor, advance: bool) -> torch.Tensor | None:
        """The memory's output for one step of normalized obs (N, D); None without memory."""
        return None

    def _trunk_input(self, obs: torch.Tensor, latent: torch.Tensor | None) -> torch.Tensor:
        return obs

    def _estimator_input(self, x: torch.Tensor, latent: torch.Tensor | None) -> torch.Tensor:
        """The MLP's estimator reads the last trunk layer."""
        return x

    # ------------------------------------------------------------------ hidden-state interface
    def hidden_shape(self, batch: int) -> tuple[int, int, int]:
        return (1, batch, 1)

    def resize_hidden(self, num_envs: int) -> None:
        """Zero rollout state for `num_envs` envs (None for the MLP)."""
        self.hidden = None

    def reset(self, dones: torch.Tensor | None = None) -> None:
        """Zero the state of envs with dones == True (all envs if None); MLP: no-op."""

    def get_hidden_state(self) -> torch.Tensor | None:
        """(layers, N, hidden) state that the next `step` will consume, or None."""
        return self.hidden

    def set_hidden_state(self, hidden: torch.Tensor | None) -> None:
        self.hidden = None if hidden is None else hidden.clone()

    # ------------------------------------------------------------------ forward passes
    @property
    def std(self) -> torch.Tensor:
        return self.log_std.exp()

    def _actor(
        self, obs: torch.Tensor, latent: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """(mean, last trunk layer, estimate | None) from normalized obs and the latent."""
        x = self.trunk(self._trunk_input(obs, latent))
        estimate = None
        if self.estimator is not None:
            estimate = self.estimator(self._estimator_input(x, latent))
        return self.mean_head(x), x, estimate

    def _forward(
        self, obs: torch.Tensor, latent: torch.Tensor | None, privileged: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """(mean, value, estimate | None) from normalized obs and the latent (if any)."""
        mean, x, estimate = self._actor(obs, latent)
        if self.critic is None:
            value = self.value_head(x).squeeze(-1)
        else:
            if privileged is None:
                raise ValueError("the asymmetric critic needs the privileged observation")
            value = self.critic(torch.cat([obs, privileged], dim=-1)).squeeze(-1)
        return mean, value, estimate

    def step(
        self, obs: torch.Tensor, privileged: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Rollout step on normalized obs (N, D) (and normalized privileged (N, P) for the
        asymmetric critic): (mean (N, A), value (N,)); advances the state.
        """
        return self._forward(obs, self._latent(obs, advance=True), privileged)[:2]

    def act_inference(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Deterministic actor step on normalized obs (N, D): (mean (N, A), estimate (N, K) or
        None); advances the state. Needs no privileged input (evaluation, deployment).
        """
        mean, _, estimate = self._actor(obs, self._latent(obs, advance=True))
        return mean, estimate

    def peek_value(
        self, obs: torch.Tensor, privileged: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Value (N,) of normalized obs from the current state without advancing it."""
        return self._forward(obs, self._latent(obs, advance=False), privileged)[1]

    def evaluate(
        self,
        obs: torch.Tensor,
        hidden: torch.Tensor | None = None,
        episode_starts: torch.Tensor | None = None,
        sequence_gru: SequenceGRU | None = None,
        privileged: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Update-time forward pass (with gradients).

        Args:
            obs: MLP: (B, D); recurrent: (L, B, D) sequences of normalized observations.
            hidden: (layers, B, H) state at each sequence's first step (recurrent only).
            episode_starts: (L, B) 1.0 where a new episode begins; if given, the state is
                zeroed there (per-episode-reset variant). None = RL² carry-over: one GRU call.
            sequence_gru: optional faster implementation of the same GRU over the window,
                called as `sequence_gru(self.memory, obs, hidden, episode_starts)` (training
                passes its compiled one); None = nn.GRU.
            privileged: normalized privileged inputs with the leading dims of `obs`
                (asymmetric critic only).

        Returns:
            mean (..., A), value (...) and the estimate (..., K) or None, with the leading
            dims of `obs`.

        """
        return self._forward(obs, None, privileged)


class RecurrentActorCritic(ActorCritic):
    """ActorCritic behind a GRU (PPO-RNN-Hidden, PPO-RNN-Concat); the GRU state lives in the
    module for the rollout and is passed in explicitly for the update.
    """

    is_recurrent = True

    def _build_memory(self) -> int:
        cfg = self.cfg
        self.concat = cfg.architecture == "ppo-rnn-concat"
        self.memory = nn.GRU(self.obs_dim, cfg.gru_hidden_size, cfg.gru_layers)
        return cfg.gru_hidden_size + (self.obs_dim if self.concat else 0)

    def _estimator_in_dim(self) -> int:
        return self.cfg.gru_hidden_size

    def _latent(self, obs: torch.Tensor, advance: bool) -> torch.Tensor:
        out, hidden = self.memory(obs.unsqueeze(0), self.hidden)
        if advance:
            self.hidden = hidden
        return out.squeeze(0)

    def _trunk_input(self, obs: torch.Tensor, latent: torch.Tensor | None) -> torch.Tensor:
        """Concat sees [GRU output, observation], Hidden the GRU output."""
        return torch.cat([latent, obs], dim=-1) if self.concat else latent

    def _estimator_input(self, x: torch.Tensor, latent: torch.Tensor | None) -> torch.Tensor:
        """The recurrent estimator reads the GRU output: the memory must identify the ground."""
        return latent

    def hidden_shape(self, batch: int) -> tuple[int, int, int]:
        return (self.cfg.gru_layers, batch, self.cfg.gru_hidden_size)

    def resize_hidden(self, num_envs: int) -> None:
        """Zero rollout state for `num_envs` envs, on the device of the weights."""
        device = self.memory.weight_hh_l0.device
        self.hidden = torch.zeros(self.hidden_shape(num_envs), device=device)

    def reset(self, dones: torch.Tensor | None = None) -> None:
        """Zero the state of envs with dones == True (all envs if None)."""
        if dones is None:
            self.hidden.zero_()
        else:
            self.hidden[:, dones.bool(), :] = 0.0

    def evaluate(
        self,
        obs: torch.Tensor,
        hidden: torch.Tensor | None = None,
        episode_starts: torch.Tensor | None = None,
        sequence_gru: SequenceGRU | None = None,
        privileged: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Update-time forward pass over (L, B, D) sequences; see ActorCritic.evaluate."""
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
        return self._forward(obs, out, privileged)


def make_actor_critic(
    obs_dim: int,
    action_dim: int,
    cfg: ModelConfig,
    num_envs: int = 1,
    privileged_dim: int = 0,
    estimator_dim: int = 0,
) -> ActorCritic:
    """The ActorCritic of `cfg`: RecurrentActorCritic for the GRU architectures (same args)."""
    cls = RecurrentActorCritic if cfg.is_recurrent else ActorCritic
    return cls(obs_dim, action_dim, cfg, num_envs, privileged_dim, estimator_dim)
