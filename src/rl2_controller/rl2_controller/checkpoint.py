"""Self-describing checkpoints: plain tensors and types, loaded with `weights_only=True`.

A checkpoint is one `torch.save`d dict of tensors, numbers, strings, lists and dicts; nothing
in it is pickled code, so loading a file from elsewhere cannot execute anything. Its
"metadata" dict says everything a user needs to run the policy (architecture, GRU config,
observation layout, joint order, default pose, action scale, training friction, actuator, code
version); the same dict is written beside exports as policy.json.
Writes are atomic (temp file + os.replace): a crash or Ctrl-C never leaves a half-written file.
Every checkpoint also carries a sha256 of its content ("checksum"), verified on load: torch.load
does not check the zip CRCs, so a flipped bit inside tensor data would otherwise load silently
as slightly different weights. Checkpoints from before the checksum load with a warning.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any

import torch

from anymal_sim import constants
from rl2_controller.networks import (
    ActorCritic,
    ModelConfig,
    make_actor_critic,
    upgrade_model_keys,
)
from rl2_controller.observation import (
    DEFAULT_OBSERVATION,
    ESTIMATOR_OUTPUTS,
    obs_layout,
    proprio_dim,
)

FORMAT_VERSION = 1
CHECKPOINT_KIND = "anymal_rl2.checkpoint"


class CheckpointError(ValueError):
    """Missing, corrupt, foreign or incompatible checkpoint file."""


def code_version() -> str:
    """Git commit of the code that produced a file (+ "-dirty" with local changes)."""
    root = Path(__file__).resolve().parents[3]

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=root, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()

    try:
        sha = git("rev-parse", "--short=12", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def policy_metadata(
    cfg: ModelConfig,
    obs_dim: int,
    action_dim: int,
    train_friction: str,
    actuator: str,
    observation: str = DEFAULT_OBSERVATION,
    **extra: Any,
) -> dict[str, Any]:
    """The metadata every checkpoint and export carries (JSON-able plain types).

    `observation` names the observation variant; "estimator" lists the estimator's outputs
    (None without one), so a deployment knows what the export's third output means.
    """
    with_scan = obs_dim > proprio_dim(observation)
    return {
        "format_version": FORMAT_VERSION,
        "algo": cfg.architecture,  # the key shipped policies have
        "obs_dim": obs_dim,
        "action_dim": action_dim,
        "joint_names": list(constants.JOINT_NAMES),
        "default_joint_pos_rad": [float(x) for x in constants.DEFAULT_JOINT_POS_RAD],
        "action_scale": constants.ACTION_SCALE,
        "policy_dt_s": constants.POLICY_DT_S,
        "gru": cfg.gru_dict(),
        "rl2_carry_hidden": cfg.rl2_carry_hidden,
        "train_friction": train_friction,
        "actuator": actuator,
        "code_version": code_version(),
        "observation": observation,
        "obs_layout": [
            [name, start, stop] for name, start, stop in obs_layout(with_scan, observation)
        ],
        "estimator": {"outputs": list(ESTIMATOR_OUTPUTS)} if cfg.estimator else None,
        "critic": "asymmetric" if cfg.asymmetric_critic else "shared",
        "model_config": {
            f.name: (list(v) if isinstance(v := getattr(cfg, f.name), tuple) else v)
            for f in dataclasses.fields(cfg)
        },
        **extra,
    }


def model_config_from_metadata(metadata: dict[str, Any]) -> ModelConfig:
    data = upgrade_model_keys(metadata["model_config"])
    known = {f.name for f in dataclasses.fields(ModelConfig)}
    if set(data) - known:
        raise CheckpointError(f"unknown model_config keys {sorted(set(data) - known)}")
    data["mlp_dims"] = tuple(data.get("mlp_dims", ModelConfig.mlp_dims))
    data["critic_dims"] = tuple(data.get("critic_dims", ModelConfig.critic_dims))
    return ModelConfig(**data)


def atomic_torch_save(obj: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(obj, tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; artefacts are shared
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


CHECKSUM_KEY = "checksum"
CHECKSUM_ALGORITHM = "sha256/content-v1"


def content_digest(data: dict[str, Any]) -> str:
    """sha256 of everything in a checkpoint dict except its checksum entry.

    Over the loaded content (keys in sorted order; tensors as dtype, shape and raw bytes; other
    values by repr), not over the file: the same numbers give the same digest whatever the zip
    layout, and any changed number, key or string changes it.
    """
    h = hashlib.sha256()

    def feed(obj: Any, where: str) -> None:
        if isinstance(obj, torch.Tensor):
            t = obj.detach().cpu().contiguous()
            h.update(f"{where}:tensor:{t.dtype}:{tuple(t.shape)}:".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
        elif isinstance(obj, dict):
            h.update(f"{where}:dict:{len(obj)}:".encode())
            for k in sorted(obj, key=lambda k: (type(k).__name__, str(k))):
                feed(obj[k], f"{where}/{type(k).__name__}:{k}")
        elif isinstance(obj, (list, tuple)):
            h.update(f"{where}:list:{len(obj)}:".encode())
            for i, v in enumerate(obj):
                feed(v, f"{where}/{i}")
        else:
            h.update(f"{where}:{type(obj).__name__}:{obj!r}:".encode())

    feed({k: v for k, v in data.items() if k != CHECKSUM_KEY}, "")
    return h.hexdigest()


def save_checkpoint(path: str | Path, metadata: dict[str, Any], **state: Any) -> Path:
    """Write {kind, format_version, metadata, **state, checksum}; state holds state_dicts and
    plain types; the checksum is `content_digest` of the rest.
    """
    payload = {"kind": CHECKPOINT_KIND, "format_version": FORMAT_VERSION, "metadata": metadata}
    data = {**payload, **state}
    data[CHECKSUM_KEY] = {"algorithm": CHECKSUM_ALGORITHM, "sha256": content_digest(data)}
    return atomic_torch_save(data, path)


def _verify_checksum(data: dict[str, Any], path: Path) -> None:
    stored = data.get(CHECKSUM_KEY)
    if stored is None:
        warnings.warn(
            f"{path} has no checksum (saved before checksums existed): loaded unverified",
            stacklevel=3,
        )
        return
    if not isinstance(stored, dict) or stored.get("algorithm") != CHECKSUM_ALGORITHM:
        raise CheckpointError(f"{path}: unknown checksum entry {stored!r}")
    actual = content_digest(data)
    if actual != stored.get("sha256"):
        raise CheckpointError(
            f"{path} is corrupt: its content does not match the checksum saved with it "
            f"(sha256 {actual[:12]}... != {str(stored.get('sha256'))[:12]}...); "
            "use another checkpoint (checkpoints/iter_*.pt) or retrain"
        )


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load and validate a checkpoint; raise CheckpointError with the reason otherwise."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # corrupt zip, pickled code, truncated file, ...
        raise CheckpointError(
            f"{path} is not a readable checkpoint (corrupt, truncated, or contains pickled "
            f"code that weights_only loading refuses): {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(data, dict) or data.get("kind") != CHECKPOINT_KIND:
        raise CheckpointError(
            f"{path} is not an anymal_rl2 checkpoint (no kind={CHECKPOINT_KIND!r})"
        )
    _verify_checksum(data, path)
    if data.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path} has format_version {data.get('format_version')}, expected {FORMAT_VERSION}"
        )
    meta = data.get("metadata", {})
    if list(meta.get("joint_names", [])) != list(constants.JOINT_NAMES):
        raise CheckpointError(
            f"{path}: joint order {meta.get('joint_names')} != {constants.JOINT_NAMES}"
        )
    for key in ("model", "metadata"):
        if key not in data:
            raise CheckpointError(f"{path} lacks {key!r}")
    # Checkpoints from before `normalize_height_scan` existed normalized every observation dim;
    # older ones name the architecture `algo`.
    configs = [meta.get("model_config"), (data.get("train_config") or {}).get("model")]
    for model_cfg in configs:
        if isinstance(model_cfg, dict):
            model_cfg.setdefault("normalize_height_scan", True)
            upgraded = upgrade_model_keys(model_cfg)
            model_cfg.clear()
            model_cfg.update(upgraded)
    return data


def model_from_checkpoint(data: dict[str, Any], num_envs: int = 1) -> ActorCritic:
    """Rebuild the ActorCritic of a loaded checkpoint (weights and normalizer)."""
    meta = data["metadata"]
    cfg = model_config_from_metadata(meta)
    weights = data["model"]
    critic_in = weights.get("critic.0.weight")  # asymmetric critic: [obs, privileged] -> ...
    estimator = weights.get("estimator.bias")
    model = make_actor_critic(
        meta["obs_dim"], meta["action_dim"], cfg, num_envs,
        privileged_dim=0 if critic_in is None else int(critic_in.shape[1]) - meta["obs_dim"],
        estimator_dim=0 if estimator is None else int(estimator.shape[0]),
    )  # fmt: skip
    try:
        model.load_state_dict(data["model"])
    except RuntimeError as exc:
        raise CheckpointError(f"weights do not match the architecture in metadata: {exc}") from exc
    return model
