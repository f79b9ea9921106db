"""The training configuration: its dataclasses, its ranges and how it is layered.

Config precedence: code defaults < training/configs/<algo>.yaml < --config file < overrides.
`build_config` is the one place a config is assembled (train.py, the campaign and the tuner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from rl2_controller.networks import ModelConfig, default_model, upgrade_model_keys
from terrain_manager.friction import normalize_condition
from training import CONFIG_DIR
from training.rl.config import ConfigError, check_range, from_dict, load_yaml, to_dict
from training.rl.ppo import PPOConfig
from training.task.env_config import EnvConfig

ACTUATORS = ("ideal_pd", "learned")  # what a policy can be trained with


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
    # Added (<= 0) on the step an episode ends by a fall, after the clip (legged_gym's
    # termination term; training/rl/reward_shaping.py): 0 = none, as in the thesis.
    termination_penalty: float = 0.0
    # Fine-tuning: a fresh run starts from this checkpoint's model (weights, normalizer, action
    # std), with its own optimizer, counters and curricula; "" = a random init. A resume ignores
    # it (the run's own checkpoint holds the fine-tuned weights).
    init_from: str = ""

    @property
    def shapes_reward(self) -> bool:
        """Whether the training reward differs from the env's (training/rl/reward_shaping.py)."""
        return (
            self.clip_reward_at_zero
            or self.penalty_scale_start != 1.0
            or self.termination_penalty != 0
        )


@dataclass(frozen=True)
class TrainConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    runner: RunnerConfig = field(default_factory=RunnerConfig)


# Settings that only make sense in a range: (low, high, low excluded). A zero or negative budget,
# clip range or learning rate does not fail where it is read, it trains nothing or garbage.
RANGES: dict[str, tuple[float, float, bool]] = {
    "runner.num_envs": (0, float("inf"), True),
    "runner.num_steps_per_env": (0, float("inf"), True),
    "runner.max_env_steps": (0, float("inf"), True),
    "runner.max_minutes": (0, float("inf"), True),
    "runner.save_interval_minutes": (0, float("inf"), False),  # 0: save every iteration
    "runner.torch_threads": (0, float("inf"), True),
    "runner.update_threads": (0, float("inf"), True),
    "runner.command_scale_ramp_env_steps": (0, float("inf"), False),
    "runner.penalty_scale_ramp_env_steps": (0, float("inf"), False),
    "ppo.num_learning_epochs": (0, float("inf"), True),
    "ppo.num_mini_batches": (0, float("inf"), True),
    "ppo.clip_param": (0, float("inf"), True),
    "ppo.gamma": (0, 1, True),
    "ppo.lam": (0, 1, False),
    "ppo.value_loss_coef": (0, float("inf"), False),
    "ppo.entropy_coef": (0, float("inf"), False),
    "ppo.learning_rate": (0, float("inf"), True),
    "ppo.desired_kl": (0, float("inf"), True),
    "ppo.max_grad_norm": (0, float("inf"), True),
    "model.gru_layers": (0, float("inf"), True),
    "model.gru_hidden_size": (0, float("inf"), True),
    "model.seq_len": (0, float("inf"), True),
    "model.init_noise_std": (0, float("inf"), True),
    "env.episode_length_s": (0, float("inf"), True),
    "env.action_clip": (0, float("inf"), True),
}


def validate(cfg: TrainConfig) -> TrainConfig:
    """`cfg` if every ranged setting is in range and the friction condition exists, else
    ConfigError naming the key, the value and the allowed range.
    """
    for key, (low, high, low_open) in RANGES.items():
        group, name = key.split(".")
        check_range(key, getattr(getattr(cfg, group), name), low, high, low_open)
    if cfg.model.is_recurrent and cfg.runner.num_steps_per_env % cfg.model.seq_len:
        raise ConfigError(
            f"runner.num_steps_per_env={cfg.runner.num_steps_per_env}: expected a multiple of "
            f"model.seq_len={cfg.model.seq_len}"
        )
    r = cfg.runner
    if not (r.termination_penalty <= 0.0 and math.isfinite(r.termination_penalty)):
        raise ConfigError(f"runner.termination_penalty={r.termination_penalty}: expected <= 0")
    if r.shapes_reward and cfg.env.only_positive_rewards:
        raise ConfigError(
            "env.only_positive_rewards=true: use runner.clip_reward_at_zero with penalty shaping"
        )
    if any(d <= 0 for d in cfg.model.mlp_dims):
        raise ConfigError(f"model.mlp_dims={list(cfg.model.mlp_dims)}: expected sizes > 0")
    try:
        normalize_condition(cfg.env.friction)
    except ValueError as exc:
        raise ConfigError(f"env.friction={cfg.env.friction!r}: {exc}") from exc
    return cfg


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """New dict: `override` merged into `base` recursively (inputs untouched)."""
    out = dict(base)
    for k, v in override.items():
        out[k] = (
            deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        )
    return out


def build_config(
    architecture: str, config_file: str | None = None, overrides: dict[str, Any] | None = None
) -> TrainConfig:
    """Defaults < training/configs/<architecture>.yaml < `config_file` < `overrides`, validated.

    A layer may still name the architecture by its old key, `model.algo`.
    """
    data = to_dict(TrainConfig(model=default_model(architecture)))
    preset = CONFIG_DIR / f"{architecture.replace('-', '_')}.yaml"
    for layer in (load_yaml(preset) if preset.exists() else {},
                  load_yaml(config_file) if config_file else {}, overrides or {}):  # fmt: skip
        data = deep_merge(data, _upgraded(layer))
    if data["model"]["architecture"] != architecture:
        raise ConfigError(
            f"config sets model.architecture={data['model']['architecture']} but --algo is "
            f"{architecture}"
        )
    return validate(from_dict(TrainConfig, data))


def _upgraded(layer: dict[str, Any]) -> dict[str, Any]:
    model = layer.get("model")
    if not isinstance(model, dict):
        return layer
    try:
        return {**layer, "model": upgrade_model_keys(model)}
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def model_architecture(algo: str) -> str:
    """The network of an experiment's algorithm: PPO-Sensor is the PPO network on the 235-D
    observation (thesis §3.5).
    """
    return "ppo" if algo == "ppo-sensor" else algo
