"""The locked configuration of the locomotion env (its YAML section `env:`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from anymal_sim import constants
from anymal_sim.model import SolverConfig
from anymal_sim.randomize import ResetRandomization
from rl2_controller import observation as obs_lib
from rl2_controller import rewards as rew
from terrain_manager.friction import DEFAULT_RANDOM_RANGE, DEFAULT_RI_INTERVAL_S
from terrain_manager.terrain import TerrainConfig
from training.task.velocity_commands import CommandConfig


@dataclass(frozen=True)
class PushConfig:
    enabled: bool = True
    interval_s: tuple[float, float] = (10.0, 15.0)
    velocity_half_range_m_s: float = 0.5  # adds U(-v, v) to world x and y base velocity


@dataclass(frozen=True)
class EnvConfig:
    friction: str = "1.0"
    friction_random_range: tuple[float, float] = DEFAULT_RANDOM_RANGE
    friction_ri_interval_s: tuple[float, float] = DEFAULT_RI_INTERVAL_S
    episode_length_s: float = constants.EPISODE_LENGTH_S
    reward_weights: rew.RewardWeights = field(default_factory=rew.RewardWeights)
    base_height_target_m: float = rew.BASE_HEIGHT_TARGET_M  # of base_height_l2 (if weighted)
    # legged_gym clips the summed reward at 0 during training; the thesis/IsaacLab does not.
    only_positive_rewards: bool = False
    commands: CommandConfig = field(default_factory=CommandConfig)
    observation_noise: bool = True
    action_clip: float = 100.0
    reset_randomization: ResetRandomization | None = field(default_factory=ResetRandomization)
    push: PushConfig = field(default_factory=PushConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    nthread: int | None = None
    # Physics backend: "mujoco" (C MuJoCo, mujoco.batch threads; the default) or "warp" (MuJoCo
    # Warp on `device`: "cpu" for tests, "cuda"/"cuda:N" on a GPU; needs the gpu extra).
    # `device` is also where the Runner puts the networks and the PPO update.
    backend: str = "mujoco"
    device: str = "cpu"
    # Where the env's per-step state and math live: "numpy" (host, float64: the CPU path, and
    # Warp with one state copy to the host per physics step) or "torch" (Warp only: tensors on
    # `device`, float32, the state never copied to the host). "auto": torch for warp on cuda.
    arrays: str = "auto"
    # Rough ground (None = flat plane) and the PPO-Sensor height scan (48 -> 235 dims).
    terrain: TerrainConfig | None = None
    height_scan: bool = False
    # Observation variant of the actor (rl2_controller.observation.OBSERVATIONS).
    observation: str = obs_lib.DEFAULT_OBSERVATION

    def __post_init__(self) -> None:
        obs_lib.check_observation(self.observation)
        check_backend(self.backend, self.device)
        if self.arrays not in ENV_ARRAYS:
            raise ValueError(f"env.arrays must be one of {ENV_ARRAYS}, got {self.arrays!r}")
        if self.arrays == "torch" and self.backend != "warp":
            raise ValueError("env.arrays 'torch' needs env.backend 'warp' (C MuJoCo is numpy)")

    @property
    def resolved_arrays(self) -> str:
        """The env's array kind, numpy or torch, "auto" resolved (torch for warp on cuda)."""
        if self.arrays != "auto":
            return self.arrays
        return "torch" if self.backend == "warp" and self.device.startswith("cuda") else "numpy"


BACKENDS = ("mujoco", "warp")
ENV_ARRAYS = ("auto", "numpy", "torch")


def check_backend(backend: str, device: str) -> None:
    """A clear error for a backend/device pair that cannot run (CUDA itself is checked later)."""
    if backend not in BACKENDS:
        raise ValueError(f"env.backend must be one of {BACKENDS}, got {backend!r}")
    if device != "cpu" and not device.startswith("cuda"):
        raise ValueError(f"env.device must be cpu, cuda or cuda:N, got {device!r}")
    if backend == "mujoco" and device != "cpu":
        raise ValueError(
            f"the mujoco backend (C MuJoCo) runs on the CPU; device {device!r} needs "
            "backend 'warp' (--backend warp)"
        )
