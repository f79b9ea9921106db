"""One loader for every evaluation tool: run directory, checkpoint, policy directory or export.

Why: a clone has the shipped policies/<name>/ (policy.pt + policy.json, no checkpoint), so tools
that only read `<run>/checkpoints/last.pt` could not evaluate what the project ships. Every tool
(evaluate, friction_sweep, rl2_carryover, hardware_gap, memory_probe) resolves its inputs here and
runs the same deterministic actor for N robots, with the GRU state zeroed at the start of the
trial and carried across episodes unless the caller resets it:

  run directory         <run>/checkpoints/last.pt (the checkpoint: weights, normalizer, config)
  checkpoint file       a `save_checkpoint` file
  policy directory      policy.pt (TorchScript, normalizer baked in) + policy.json
  exported policy.pt    a TorchScript export (its metadata beside it or embedded)

An export carries no training config, so its evaluation env is the default task env with the
policy's training friction (and the height scan if its observation has one); rough-terrain
training settings are unknown there and the ground is flat unless the test condition says so.
"""

from __future__ import annotations

import zipfile
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rl2_controller.checkpoint import CheckpointError, load_checkpoint, model_from_checkpoint
from rl2_controller.export import METADATA_FILE, POLICY_FILE
from rl2_controller.observation import DEFAULT_OBSERVATION, proprio_dim
from rl2_controller.policy import DeployedPolicy, PolicyLoadError
from training.task.conditions import FRICTIONS

RUN_CHECKPOINT = Path("checkpoints") / "last.pt"


@dataclass(frozen=True)
class PolicySource:
    """A loaded policy and what the evaluation needs to know about its training.

    Attributes:
        path: what the user gave (run or policy directory, or a file).
        file: the file that was loaded.
        metadata: the policy metadata (checkpoint "metadata" or policy.json).
        train_config: the training config dict; for an export only {"env": {...}} rebuilt from
            the metadata (see the module docstring).
        checkpoint: the loaded checkpoint dict, or None for an export.
        module: the TorchScript actor of an export, or None for a checkpoint.

    """

    path: Path
    file: Path
    metadata: dict[str, Any]
    train_config: dict[str, Any]
    checkpoint: dict[str, Any] | None = None
    module: Any = field(default=None, repr=False)

    @property
    def info(self) -> dict[str, Any]:
        """{"metadata", "train_config"}: what tables.algo_name and train_label read."""
        return {"metadata": self.metadata, "train_config": self.train_config}

    @property
    def actuator(self) -> str:
        """The drive the policy was trained with ("none" = an untrained test export: ideal PD)."""
        name = self.metadata["actuator"]
        return "ideal_pd" if name == "none" else name

    def actor(self, num_envs: int) -> BatchActor:
        """A fresh deterministic actor for `num_envs` robots, GRU state zero."""
        if self.checkpoint is not None:
            return _CheckpointActor(model_from_checkpoint(self.checkpoint, num_envs).eval())
        return _ExportActor(self.module, self.metadata, num_envs)


class BatchActor(ABC):
    """Deterministic (mean) actions for N robots from raw observations; the GRU state carried."""

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions (N, A) for raw observations (N, D); advances the GRU state."""

    @abstractmethod
    def reset(self, ended: np.ndarray) -> None:
        """Zero the GRU state of the robots where `ended` (N,) is True (MLP: no-op)."""

    @property
    @abstractmethod
    def hidden(self) -> torch.Tensor | None:
        """(layers, N, H) state after the last `act`, or None for the MLP."""

    # (N, K) ground estimate of the last `act` (policies with an estimator head), else None
    last_estimate: np.ndarray | None = None


class _CheckpointActor(BatchActor):
    """The training module: its normalizer, then `step` (the rollout's own forward pass)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def act(self, obs: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
            mean, estimate = self.model.act_inference(self.model.normalizer(x))
        self.last_estimate = None if estimate is None else estimate.numpy()
        return mean.numpy()

    def reset(self, ended: np.ndarray) -> None:
        with torch.inference_mode():  # the state is an inference tensor: change it in that mode
            self.model.reset(torch.from_numpy(np.asarray(ended, dtype=bool)))

    @property
    def hidden(self) -> torch.Tensor | None:
        return self.model.get_hidden_state()


class _ExportActor(BatchActor):
    """The exported TorchScript actor (normalizer baked in), the GRU state held here."""

    def __init__(self, module: Any, metadata: dict[str, Any], num_envs: int) -> None:
        self.module = module
        gru = metadata["gru"]
        self.recurrent = gru is not None
        shape = (gru["layers"], num_envs, gru["hidden_size"]) if gru else (1, num_envs, 1)
        self.h = torch.zeros(shape)

    def act(self, obs: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
            out = self.module(x, self.h)  # (actions, h_new[, ground_estimate])
        self.h = out[1].clone()
        self.last_estimate = out[2].numpy() if len(out) > 2 else None
        return out[0].numpy()

    def reset(self, ended: np.ndarray) -> None:
        if self.recurrent:
            with torch.inference_mode():
                self.h[:, torch.from_numpy(np.asarray(ended, dtype=bool))] = 0.0

    @property
    def hidden(self) -> torch.Tensor | None:
        return self.h if self.recurrent else None


def policy_file(path: str | Path) -> Path | None:
    """The file `load_policy(path)` would read, or None if `path` holds no policy."""
    p = Path(path)
    if p.is_dir():
        for candidate in (p / RUN_CHECKPOINT, p / POLICY_FILE):
            if candidate.is_file():
                return candidate
        return None
    return p if p.is_file() else None


def load_policy(path: str | Path) -> PolicySource:
    """Load a run directory, checkpoint, policy directory or exported policy.pt.

    Raises:
        CheckpointError: nothing loadable at `path` (the message says what was looked for),
            or a corrupt checkpoint/export.

    """
    p = Path(path)
    file = policy_file(p)
    if file is None:
        raise CheckpointError(
            f"{p}: no policy here: expected a run directory ({RUN_CHECKPOINT}), a policy "
            f"directory ({POLICY_FILE} + {METADATA_FILE}), a checkpoint or an exported .pt file"
        )
    if not _is_torchscript(file):
        data = load_checkpoint(file)
        return PolicySource(p, file, data["metadata"], data["train_config"], checkpoint=data)
    try:
        deployed = DeployedPolicy.load(file, backend="torchscript")
    except PolicyLoadError as exc:
        raise CheckpointError(str(exc)) from exc
    meta = deployed.metadata
    return PolicySource(p, file, meta, {"env": export_env(meta)}, module=deployed.module)


def export_env(metadata: dict[str, Any]) -> dict[str, Any]:
    """The evaluation env config of an export: its training friction (FI 1.0 if it has none,
    as an untrained test export), its observation variant, and the height scan if its
    observation is longer than that variant's proprioceptive part.
    """
    friction = str(metadata.get("train_friction"))
    observation = metadata.get("observation", DEFAULT_OBSERVATION)
    return {
        "friction": friction if friction in FRICTIONS else "1.0",
        "observation": observation,
        "height_scan": int(metadata["obs_dim"]) > proprio_dim(observation),
    }


def _is_torchscript(file: Path) -> bool:
    """A TorchScript archive has code/ and constants.pkl; a torch.save checkpoint has neither."""
    try:
        with zipfile.ZipFile(file) as z:
            names = z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False  # let load_checkpoint report what is wrong with it
    return any(n.endswith("/constants.pkl") or "/code/" in n for n in names)
