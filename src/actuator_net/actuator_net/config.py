"""Locked configuration of the actuator-net pipeline: data generation and training.

Defaults live in the frozen dataclasses; config/actuator_net.yaml overrides them. A mistyped key
is an error, never silently ignored. The ground-truth drive itself is `sea.SeaParams`: it is
the "hardware", not a knob of this pipeline.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

PACKAGE_DIR: Path = Path(__file__).resolve().parent
DEFAULT_CONFIG: Path = PACKAGE_DIR.parent / "config" / "actuator_net.yaml"
DEFAULT_WEIGHTS: Path = PACKAGE_DIR / "weights" / "anydrive_mlp.npz"
SPLITS: tuple[str, ...] = ("train", "val", "test")


@dataclass(frozen=True)
class GenerateConfig:
    seed: int = 0
    episode_s: float = 8.0
    train_envs_per_family: int = 48
    val_envs_per_family: int = 8
    test_envs_per_family: int = 8
    out_dir: str = "data/actuator"
    nthread: int = 2

    def envs_per_family(self, split: str) -> int:
        return {
            "train": self.train_envs_per_family,
            "val": self.val_envs_per_family,
            "test": self.test_envs_per_family,
        }[split]


@dataclass(frozen=True)
class TrainConfig:
    seed: int = 0
    taps: tuple[int, ...] = (0, 1, 2)  # history indices in physics steps (0 = now)
    hidden: tuple[int, ...] = (32, 32)
    activation: str = "softsign"  # softsign | tanh | elu
    linear_skip: bool = False  # add a linear input -> output path (see net.MlpNet)
    epochs: int = 30
    batch_size: int = 4096
    lr: float = 3e-3
    samples_per_epoch: int = 1_000_000
    threads: int = 1


@dataclass(frozen=True)
class ActuatorNetConfig:
    generate: GenerateConfig = field(default_factory=GenerateConfig)
    train: TrainConfig = field(default_factory=TrainConfig)


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(names)
    if unknown:
        raise ValueError(f"unknown key(s) {sorted(unknown)} in {where}; known: {sorted(names)}")
    kwargs = {}
    for key, value in data.items():
        default = getattr(cls(), key)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, dict):
                raise ValueError(f"{where}.{key} must be a mapping")
            kwargs[key] = _build(type(default), value, f"{where}.{key}")
        else:
            kwargs[key] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)


def load_config(path: str | Path | None = None) -> ActuatorNetConfig:
    """Read the YAML at `path` (default: the package's config/actuator_net.yaml)."""
    path = Path(path) if path is not None else DEFAULT_CONFIG
    if not path.exists():
        return ActuatorNetConfig()
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path} must contain a mapping at top level")
    return _build(ActuatorNetConfig, data, path.name)
