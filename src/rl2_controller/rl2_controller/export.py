"""TorchScript export for deployment: (obs (B, D) raw, h (layers, B, H)) -> (action, h_new).

The export is the deterministic actor only (mean action), with the observation normalizer baked
in, so the controller node feeds raw observations and never normalizes twice. The GRU state is
an explicit input/output instead of a buffer: the node owns it (RL² carry-over, publishing it,
resetting it on request). For the MLP, `h` is a dummy (1, B, 1) tensor passed through.
A policy trained with the ground estimator returns a third output, the estimate (B, K) whose
names are metadata["estimator"]["outputs"] (e.g. μ and the base velocity); the critic, which
reads privileged simulator state, is never exported.

policy.onnx is written beside it (if the optional `onnx` package is installed: extra [onnx]):
`torch.jit` is deprecated in torch 2.13 and C++ deployment stacks load ONNX. It is exported from
the TorchScript module itself (torch.onnx's TorchScript-based exporter, `dynamo=False`: the
dynamo one needs onnxscript, and tracing the scripted module keeps the .pt the single source
of the numbers), with the recurrent state explicit: inputs `obs` (B, D), `h_in` (layers, B, H);
outputs `actions` (B, A), `h_out`, and `ground_estimate` (B, K) when the module returns a third
output (policies with an estimator head). The policy.json content is in the model's
metadata_props under "policy.json".
"""

from __future__ import annotations

import copy
import io
import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import torch
from torch import nn

from rl2_controller.networks import ActorCritic

POLICY_FILE = "policy.pt"
METADATA_FILE = "policy.json"
ONNX_FILE = "policy.onnx"
ONNX_INPUTS = ("obs", "h_in")
ONNX_OUTPUTS = ("actions", "h_out", "ground_estimate")  # the third only with an estimator head
ONNX_METADATA_KEY = "policy.json"
ONNX_OPSET = 17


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


def export_policy(ac: ActorCritic, metadata: dict, out_dir: str | Path, onnx: bool = True) -> Path:
    """Write `out_dir`/policy.pt (TorchScript), policy.json (metadata) and, with `onnx` and the
    onnx package installed, policy.onnx; return the dir.

    The metadata is also embedded in the TorchScript archive (extra file "metadata.json") and
    the ONNX model, so a lone policy.pt or policy.onnx stays self-describing. An export is a
    CPU artefact: a model trained on a GPU is copied to the CPU first, and the whole export runs
    with the CPU as torch's default device (the ONNX exporter creates tensors of its own).
    """
    if any(p.device.type != "cpu" for p in ac.parameters()):
        ac = copy.deepcopy(ac).cpu()
    with torch.device("cpu"):
        return _export_on_cpu(ac, metadata, Path(out_dir), onnx)


def _export_on_cpu(ac: ActorCritic, metadata: dict, out: Path, onnx: bool) -> Path:
    blob = json.dumps(metadata, indent=2, sort_keys=True)
    scripted = scripted_actor(ac)
    _atomic_write_bytes(
        out / POLICY_FILE,
        lambda p: torch.jit.save(scripted, p, _extra_files={"metadata.json": blob}),
    )
    _atomic_write_bytes(out / METADATA_FILE, lambda p: Path(p).write_text(blob + "\n"))
    if onnx:
        if onnx_available():
            export_onnx(scripted, metadata, out / ONNX_FILE)
        else:
            warnings.warn(
                f"{out / ONNX_FILE} not written: the onnx package is not installed "
                "(pip install '.[onnx]')",
                stacklevel=2,
            )
    return out


def onnx_available() -> bool:
    """Whether the optional `onnx` package (extra [onnx]) can be imported."""
    try:
        import onnx  # noqa: F401
    except ImportError:
        return False
    return True


def export_onnx(module: Any, metadata: dict, path: str | Path) -> Path:
    """Write the ONNX model of an exported actor (TorchScript or nn.Module) to `path`.

    The number of outputs (2, or 3 with a ground-estimate head) and the observation size come
    from the module and the metadata, never from constants, so a 45-D observation or an
    estimator head export the same way. Batch is a dynamic axis of every input and output.
    """
    import onnx

    obs_dim = int(metadata["obs_dim"])
    gru = metadata.get("gru")
    h_shape = (gru["layers"], 1, gru["hidden_size"]) if gru else (1, 1, 1)
    example = (torch.zeros(1, obs_dim), torch.zeros(h_shape))
    with torch.no_grad():
        n_out = len(module(*example))
    if n_out not in (2, 3):
        raise ValueError(f"the policy module returns {n_out} outputs, expected 2 or 3")
    outputs = list(ONNX_OUTPUTS[:n_out])
    axes = {
        "obs": {0: "batch"},
        "h_in": {1: "batch"},
        "actions": {0: "batch"},
        "h_out": {1: "batch"},
    }
    if n_out == 3:
        axes["ground_estimate"] = {0: "batch"}
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch's deprecation notes about its own exporters
        torch.onnx.export(
            module, example, buffer, input_names=list(ONNX_INPUTS), output_names=outputs,
            dynamic_axes=axes, opset_version=ONNX_OPSET, dynamo=False,
        )  # fmt: skip
    model = onnx.load_from_string(buffer.getvalue())
    entry = model.metadata_props.add()
    entry.key, entry.value = ONNX_METADATA_KEY, json.dumps(metadata, indent=2, sort_keys=True)
    onnx.checker.check_model(model)
    path = Path(path)
    _atomic_write_bytes(path, lambda p: Path(p).write_bytes(model.SerializeToString()))
    return path
