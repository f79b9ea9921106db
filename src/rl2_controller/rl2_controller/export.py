"""TorchScript export for deployment: (obs (B, D) raw, h (layers, B, H)) -> (action, h_new).

The export is the deterministic actor only (mean action), with the observation normalizer baked
in, so the controller node feeds raw observations and never normalizes twice. The GRU state is
an explicit input/output instead of a buffer: the node owns it (RL² carry-over, publishing it,
resetting it on request). For the MLP, `h` is a dummy (1, B, 1) tensor passed through.
A policy trained with the ground estimator returns a third output, the estimate (B, K) whose
names are metadata["estimator"]["outputs"] (e.g. μ and the base velocity); the critic, which
reads privileged simulator state, is never exported.
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
from pathlib import Path

import torch
from torch import nn

from rl2_controller.networks import ActorCritic

POLICY_FILE = "policy.pt"
METADATA_FILE = "policy.json"


class _MlpActor(nn.Module):
    def __init__(self, ac: ActorCritic) -> None:
        super().__init__()
        self.normalizer = copy.deepcopy(ac.normalizer)
        self.trunk = copy.deepcopy(ac.trunk)
        self.mean_head = copy.deepcopy(ac.mean_head)

    def forward(self, obs: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.mean_head(self.trunk(self.normalizer(obs))), h


class _MlpEstimatorActor(_MlpActor):
    def __init__(self, ac: ActorCritic) -> None:
        super().__init__(ac)
        self.estimator = copy.deepcopy(ac.estimator)

    def forward(  # type: ignore[override]
        self, obs: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self.trunk(self.normalizer(obs))
        return self.mean_head(x), h, self.estimator(x)


class _GruActor(nn.Module):
    def __init__(self, ac: ActorCritic) -> None:
        super().__init__()
        assert ac.memory is not None
        self.concat = ac.concat
        self.normalizer = copy.deepcopy(ac.normalizer)
        self.memory = copy.deepcopy(ac.memory)
        self.trunk = copy.deepcopy(ac.trunk)
        self.mean_head = copy.deepcopy(ac.mean_head)

    def forward(self, obs: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.normalizer(obs)
        out, h_new = self.memory(x.unsqueeze(0), h)
        feat = out.squeeze(0)
        if self.concat:
            feat = torch.cat([feat, x], dim=-1)
        return self.mean_head(self.trunk(feat)), h_new


class _GruEstimatorActor(_GruActor):
    def __init__(self, ac: ActorCritic) -> None:
        super().__init__(ac)
        self.estimator = copy.deepcopy(ac.estimator)

    def forward(  # type: ignore[override]
        self, obs: torch.Tensor, h: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self.normalizer(obs)
        out, h_new = self.memory(x.unsqueeze(0), h)
        gru_out = out.squeeze(0)
        feat = torch.cat([gru_out, x], dim=-1) if self.concat else gru_out
        return self.mean_head(self.trunk(feat)), h_new, self.estimator(gru_out)


def scripted_actor(ac: ActorCritic) -> torch.jit.ScriptModule:
    """TorchScript of the deterministic actor of `ac` (a detached copy, eval mode, float32)."""
    if ac.estimator is not None:
        module = _GruEstimatorActor(ac) if ac.is_recurrent else _MlpEstimatorActor(ac)
    else:
        module = _GruActor(ac) if ac.is_recurrent else _MlpActor(ac)
    module = module.float().eval()
    for p in module.parameters():
        p.requires_grad_(False)
    return torch.jit.script(module)


def _atomic_write_bytes(path: Path, write) -> None:  # noqa: ANN001 - small local helper
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; artefacts are shared
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def export_policy(ac: ActorCritic, metadata: dict, out_dir: str | Path) -> Path:
    """Write `out_dir`/policy.pt (TorchScript) and policy.json (metadata); return the dir.

    The metadata is also embedded in the TorchScript archive (extra file "metadata.json"),
    so a lone policy.pt stays self-describing.
    """
    out = Path(out_dir)
    blob = json.dumps(metadata, indent=2, sort_keys=True)
    scripted = scripted_actor(ac)
    _atomic_write_bytes(
        out / POLICY_FILE,
        lambda p: torch.jit.save(scripted, p, _extra_files={"metadata.json": blob}),
    )
    _atomic_write_bytes(out / METADATA_FILE, lambda p: Path(p).write_text(blob + "\n"))
    return out
