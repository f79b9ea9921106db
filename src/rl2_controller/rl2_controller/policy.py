"""Deployment API: load an exported policy and run it one observation at a time.

This is the contract the controller node uses. A policy directory holds policy.pt (TorchScript,
normalizer baked in) and policy.json (metadata). The GRU state is kept across `act` calls and
is only zeroed by `reset()`: RL² carry-over, the adaptation memory survives episode boundaries.

Backend: "auto" (default) evaluates the actor with numpy (rl2_controller.numpy_actor, about 3x
faster for one robot) once it has reproduced the TorchScript outputs on a test sequence, and
falls back to TorchScript otherwise; "numpy" makes a mismatch a load error; "torchscript"
always calls the TorchScript module; "onnx" runs policy.onnx (beside policy.pt) with
onnxruntime (optional extra [onnx]) once it has reproduced the TorchScript outputs, and is a
load error when onnxruntime or the file is missing or the outputs differ: asked for explicitly,
it never falls back silently. A module with a third output (a ground-estimate head) works with
every backend that supports it; its last value is `ground_estimate`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from anymal_sim import constants
from rl2_controller.checkpoint import FORMAT_VERSION, policy_metadata
from rl2_controller.export import (
    METADATA_FILE,
    ONNX_FILE,
    ONNX_INPUTS,
    POLICY_FILE,
    export_policy,
)
from rl2_controller.networks import default_model, make_actor_critic
from rl2_controller.numpy_actor import NumpyActor
from rl2_controller.observation import (
    DEFAULT_OBSERVATION,
    ESTIMATOR_OUTPUTS,
    check_observation,
    proprio_dim,
)

BACKENDS = ("auto", "numpy", "torchscript", "onnx")
NUMPY_TOLERANCE = 1e-4  # max |numpy - TorchScript| over actions and GRU states (float32 noise)
ONNX_TOLERANCE = 1e-4  # max |onnxruntime - TorchScript| over all outputs (float32 noise)

REQUIRED_KEYS: tuple[str, ...] = (
    "format_version", "algo", "obs_dim", "action_dim", "joint_names", "default_joint_pos_rad",
    "action_scale", "policy_dt_s", "gru", "rl2_carry_hidden", "train_friction", "actuator",
    "code_version", "obs_layout",
)  # fmt: skip


class PolicyLoadError(ValueError):
    """Missing, corrupt or incompatible policy file."""


def _run_dir_hint(path: Path) -> str:
    """What to pass instead when `path` is a training run (or a campaign's kept checkpoint)."""
    if not (path / "checkpoints" / "last.pt").is_file():
        return ""
    if (path / "policy" / POLICY_FILE).is_file():
        return f"; {path} is a training run: its exported policy is {path / 'policy'}"
    return (
        f"; {path} holds a training checkpoint, not an export: write one with "
        f"`python training/train.py --resume {path} --iterations 0` (then pass {path / 'policy'})"
    )


def _resolve(path: str | Path) -> tuple[Path, Path | None]:
    p = Path(path)
    if p.is_dir():
        return p / POLICY_FILE, p / METADATA_FILE
    return p, p.with_name(METADATA_FILE)


def _check_metadata(meta: Any, where: Path) -> dict[str, Any]:
    if not isinstance(meta, dict):
        raise PolicyLoadError(f"{where}: metadata is not a JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise PolicyLoadError(f"{where}: metadata lacks {missing}")
    if meta["format_version"] != FORMAT_VERSION:
        raise PolicyLoadError(
            f"{where}: format_version {meta['format_version']}, this code reads {FORMAT_VERSION}"
        )
    if list(meta["joint_names"]) != list(constants.JOINT_NAMES):
        raise PolicyLoadError(
            f"{where}: joint order {meta['joint_names']} differs from "
            f"{list(constants.JOINT_NAMES)}"
        )
    observation = meta.setdefault("observation", DEFAULT_OBSERVATION)  # older exports: 48-D
    try:
        expected = proprio_dim(check_observation(observation))
    except ValueError as exc:
        raise PolicyLoadError(f"{where}: {exc}") from exc
    if meta["obs_dim"] != expected:  # the blind deployment has no height scan
        raise PolicyLoadError(
            f"{where}: obs_dim {meta['obs_dim']} != {expected} of observation {observation!r}"
        )
    estimator = meta.setdefault("estimator", None)
    if estimator is not None and not (
        isinstance(estimator, dict) and isinstance(estimator.get("outputs"), list)
    ):
        raise PolicyLoadError(f"{where}: estimator must be null or {{'outputs': [names]}}")
    if meta["action_dim"] != constants.NUM_JOINTS:
        raise PolicyLoadError(
            f"{where}: action_dim {meta['action_dim']} != {constants.NUM_JOINTS}"
        )
    return meta


class DeployedPolicy:
    """A loaded TorchScript policy with its GRU state (single robot, batch size 1)."""

    def __init__(
        self, module: torch.jit.ScriptModule, metadata: dict[str, Any], backend: str = "auto"
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.module = module
        self.metadata = metadata
        gru = metadata["gru"]
        self._h_shape = (gru["layers"], 1, gru["hidden_size"]) if gru else (1, 1, 1)
        self._is_recurrent = gru is not None
        self._h = torch.zeros(self._h_shape)
        est = metadata.get("estimator")
        self.estimator_outputs: tuple[str, ...] = tuple(est["outputs"]) if est else ()
        self._estimate: np.ndarray | None = None
        self._requested_backend = backend
        self._numpy: NumpyActor | None = None
        self._h_np = np.zeros((self._h_shape[0], self._h_shape[2]))
        self.backend = "torchscript"
        self.backend_note = ""  # why numpy was not used, if it was asked for
        self._onnx: Any = None  # onnxruntime.InferenceSession with backend "onnx"
        self._h_onnx = np.zeros(self._h_shape, dtype=np.float32)

    @classmethod
    def load(cls, path: str | Path, backend: str = "auto") -> DeployedPolicy:
        """Load a policy directory (policy.pt + policy.json) or a policy.pt file."""
        pt, meta_path = _resolve(path)
        if not pt.is_file():
            raise PolicyLoadError(f"policy file {pt} does not exist{_run_dir_hint(Path(path))}")
        extra = {"metadata.json": ""}
        try:
            module = torch.jit.load(str(pt), map_location="cpu", _extra_files=extra)
        except Exception as exc:  # not a TorchScript archive, truncated, ...
            raise PolicyLoadError(
                f"{pt} is not a loadable TorchScript policy: {type(exc).__name__}: {exc}"
            ) from exc
        try:
            if meta_path is not None and meta_path.is_file():
                meta = json.loads(meta_path.read_text())
                where = meta_path
            elif extra["metadata.json"]:
                meta = json.loads(extra["metadata.json"])
                where = pt
            else:
                raise PolicyLoadError(f"{pt}: no {METADATA_FILE} beside it and none embedded")
        except json.JSONDecodeError as exc:
            raise PolicyLoadError(f"metadata of {pt} is not valid JSON: {exc}") from exc
        policy = cls(module.eval(), _check_metadata(meta, where), backend)
        policy._self_test()
        if backend == "onnx":
            policy._select_onnx(pt.with_name(ONNX_FILE))
        elif backend != "torchscript":
            policy._select_numpy()
        return policy

    def _self_test(self) -> None:
        """One forward pass on zeros, so a shape mismatch fails at load, not at 50 Hz."""
        try:
            out = self.module(torch.zeros(1, self.metadata["obs_dim"]), torch.zeros(self._h_shape))
        except Exception as exc:
            raise PolicyLoadError(f"policy does not run on its declared shapes: {exc}") from exc
        k = len(self.estimator_outputs)
        if len(out) != (3 if k else 2):
            raise PolicyLoadError(
                f"policy returns {len(out)} outputs; its metadata declares "
                f"{'an estimator (3 outputs)' if k else 'no estimator (2 outputs)'}"
            )
        a, h = out[0], out[1]
        if tuple(a.shape) != (1, self.metadata["action_dim"]) or tuple(h.shape) != self._h_shape:
            raise PolicyLoadError(f"policy returned shapes {tuple(a.shape)}, {tuple(h.shape)}")
        if k and tuple(out[2].shape) != (1, k):
            raise PolicyLoadError(f"estimate has shape {tuple(out[2].shape)}, expected (1, {k})")

    def _select_numpy(self) -> None:
        """Use the numpy actor if it matches TorchScript on a 32-step sequence from zero state."""
        try:
            actor = NumpyActor(self.module, self.metadata)
        except (ValueError, KeyError, AttributeError) as exc:
            problem = f"no numpy version of this network: {exc}"
        else:
            rng = np.random.default_rng(0)
            h_np, worst = np.zeros_like(self._h_np), 0.0
            h_ts = torch.zeros(self._h_shape)
            with torch.inference_mode():
                for _ in range(32):
                    obs = rng.normal(0.0, 2.0, self.metadata["obs_dim"])
                    out = self.module(torch.from_numpy(obs).float().unsqueeze(0), h_ts)
                    a_ts, h_ts = out[0], out[1]
                    a_np, h_np = actor(obs, h_np)
                    worst = max(worst, float(np.abs(a_np - a_ts.numpy()[0]).max()))
                    if len(out) == 3:
                        assert actor.last_estimate is not None, "numpy actor lacks the estimator"
                        diff = np.abs(actor.last_estimate - out[2].numpy()[0]).max()
                        worst = max(worst, float(diff))
                    if self._is_recurrent:
                        worst = max(worst, float(np.abs(h_np - h_ts.numpy()[:, 0]).max()))
            if worst <= NUMPY_TOLERANCE:
                self._numpy, self.backend = actor, "numpy"
                return
            problem = f"numpy actor differs from TorchScript by {worst:.2e}"
        if self._requested_backend == "numpy":
            raise PolicyLoadError(f"backend numpy: {problem}")
        self.backend_note = problem

    def _select_onnx(self, path: Path) -> None:
        """Use onnxruntime on `path` if it matches TorchScript on a 32-step sequence."""
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise PolicyLoadError(
                f"backend onnx needs onnxruntime (pip install '.[onnx]'): {exc}"
            ) from exc
        if not path.is_file():
            raise PolicyLoadError(
                f"backend onnx: {path} does not exist (re-export: "
                "training/experiments/ship_policy.py --reexport)"
            )
        try:
            options = ort.SessionOptions()
            options.intra_op_num_threads = options.inter_op_num_threads = 1  # one robot, 50 Hz
            session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # not an ONNX model, truncated, ...
            raise PolicyLoadError(f"{path} is not a loadable ONNX policy: {exc}") from exc
        names = [i.name for i in session.get_inputs()]
        if names != list(ONNX_INPUTS):
            raise PolicyLoadError(f"{path}: inputs {names}, expected {list(ONNX_INPUTS)}")
        worst = onnx_parity(session, self.module, self.metadata)
        if worst > ONNX_TOLERANCE:
            raise PolicyLoadError(f"backend onnx: {path} differs from TorchScript by {worst:.2e}")
        self._onnx, self.backend = session, "onnx"

    def reset(self) -> None:
        """Zero the GRU state (no-op for the MLP)."""
        self._h.zero_()
        self._h_np[:] = 0.0
        self._estimate = None
        self._h_onnx[:] = 0.0

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Raw action (12,) float64 for one observation (obs_dim,), deterministic mean."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        if x.shape[0] != self.metadata["obs_dim"]:
            raise ValueError(f"obs must have {self.metadata['obs_dim']} values, got {x.shape[0]}")
        if self._numpy is not None:
            action, self._h_np = self._numpy(x, self._h_np)
            self._estimate = self._numpy.last_estimate
            return action
        if self._onnx is not None:
            feed = {"obs": x.astype(np.float32)[None], "h_in": self._h_onnx}
            out = self._onnx.run(None, feed)
            self._h_onnx = out[1]
            if len(out) > 2:
                self._estimate = out[2][0].astype(np.float64)
            return out[0][0].astype(np.float64)
        with torch.inference_mode():
            out = self.module(torch.from_numpy(x.astype(np.float32)).unsqueeze(0), self._h)
        self._h = out[1].clone()
        if len(out) == 3:
            self._estimate = out[2].squeeze(0).numpy().astype(np.float64)
        return out[0].squeeze(0).numpy().astype(np.float64)

    @property
    def ground_estimate(self) -> dict[str, float] | None:
        """The estimator's outputs of the latest `act` by name (e.g. "mu"), or None."""
        if not self.estimator_outputs or self._estimate is None:
            return None
        return {k: float(v) for k, v in zip(self.estimator_outputs, self._estimate, strict=True)}

    @property
    def hidden_state(self) -> np.ndarray | None:
        """Flat copy of the GRU state (layers * hidden,), or None for the MLP."""
        if not self._is_recurrent:
            return None
        if self._numpy is not None:
            return self._h_np.reshape(-1).copy()
        if self._onnx is not None:
            return self._h_onnx.reshape(-1).astype(np.float64)
        return self._h.reshape(-1).numpy().copy()


def onnx_parity(session: Any, module: Any, metadata: dict[str, Any], steps: int = 32) -> float:
    """Max |onnxruntime - TorchScript| over every output of a `steps`-long sequence from the
    zero state (random observations, std 2), each side carrying its own recurrent state.
    """
    gru = metadata["gru"]
    h_shape = (gru["layers"], 1, gru["hidden_size"]) if gru else (1, 1, 1)
    rng = np.random.default_rng(0)
    h_ts, h_ox, worst = torch.zeros(h_shape), np.zeros(h_shape, dtype=np.float32), 0.0
    with torch.inference_mode():
        for _ in range(steps):
            obs = rng.normal(0.0, 2.0, (1, metadata["obs_dim"])).astype(np.float32)
            ref = module(torch.from_numpy(obs), h_ts)
            got = session.run(None, {"obs": obs, "h_in": h_ox})
            if len(got) != len(ref):
                return float("inf")
            for r, g in zip(ref, got):
                worst = max(worst, float(np.abs(r.numpy() - g).max()))
            h_ts, h_ox = ref[1], got[1]
    return worst


def export_untrained_policy(
    out_dir: str | Path,
    algo: str = "ppo-rnn-concat",
    seed: int = 0,
    observation: str = DEFAULT_OBSERVATION,
    estimator: bool = False,
) -> Path:
    """Write policy.pt + policy.json of a randomly initialised network (for node tests)."""
    torch.manual_seed(seed)
    cfg = default_model(algo, estimator=estimator)
    dim = proprio_dim(observation)
    model = make_actor_critic(dim, constants.NUM_JOINTS, cfg, estimator_dim=len(ESTIMATOR_OUTPUTS))
    meta = policy_metadata(
        cfg, dim, constants.NUM_JOINTS, train_friction="none", actuator="none",
        observation=observation, trained=False, seed=seed,
    )  # fmt: skip
    return export_policy(model, meta, out_dir)
