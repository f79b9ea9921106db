"""The exported actor evaluated with numpy: the controller's 50 Hz path for one robot.

For a batch of one, TorchScript spends most of its time dispatching ~20 tiny ops (about 75 µs
per call alone, 3x that next to four other processes on two cores); the same arithmetic in
numpy takes about a third of it. The weights come from the TorchScript module itself, and
`DeployedPolicy` only uses this path after checking that it reproduces the TorchScript
outputs and GRU states on a test sequence, so the .pt file stays the single source of truth.

Equations (PyTorch's GRU, gate order r, z, n):
    r = σ(W_ir x + b_ir + W_hr h + b_hr),  z = σ(W_iz x + b_iz + W_hz h + b_hz)
    n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn)),  h' = (1 − z) ⊙ n + z ⊙ h
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _elu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0) + np.expm1(np.minimum(x, 0.0))  # x > 0: x + 0; else 0 + e^x - 1


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


_ACTIVATIONS = {"elu": _elu, "relu": lambda x: np.maximum(x, 0.0), "tanh": np.tanh}


class NumpyActor:
    """Deterministic actor: (raw obs (D,), h (layers, H)) -> (action (A,), h_new), float64."""

    def __init__(self, module: Any, metadata: dict[str, Any]) -> None:
        """Read the weights of an exported TorchScript actor; ValueError if the layout is new."""
        cfg = metadata.get("model_config") or {}
        activation = cfg.get("activation", "elu")
        if activation not in _ACTIVATIONS:
            raise ValueError(f"activation {activation!r} has no numpy version")
        self._act = _ACTIVATIONS[activation]
        sd = {k: v.detach().cpu().double().numpy() for k, v in module.state_dict().items()}
        self.concat = metadata["algo"] == "ppo-rnn-concat"
        if "normalizer.mean" in sd:
            norm = module.normalizer
            self._mean = sd.pop("normalizer.mean")
            self._scale = 1.0 / (np.sqrt(sd.pop("normalizer.var")) + float(norm.eps))
            self._clip = float(norm.clip)
            raw = sd.pop("normalizer.raw", None)  # exports before the raw height scan have none
            self._raw = None if raw is None else raw.astype(bool)
            sd.pop("normalizer.count", None)
        else:
            self._mean, self._scale, self._clip, self._raw = None, None, np.inf, None
        gru = metadata.get("gru")
        self.gru: list[tuple[np.ndarray, ...]] = []
        for i in range(gru["layers"] if gru else 0):
            keys = ("weight_ih", "weight_hh", "bias_ih", "bias_hh")
            self.gru.append(tuple(sd.pop(f"memory.{k}_l{i}") for k in keys))
        self.trunk: list[tuple[np.ndarray, np.ndarray]] = []
        i = 0
        while f"trunk.{i}.weight" in sd:
            self.trunk.append((sd.pop(f"trunk.{i}.weight"), sd.pop(f"trunk.{i}.bias")))
            i += 2  # Linear, activation, Linear, ...
        self.head = (sd.pop("mean_head.weight"), sd.pop("mean_head.bias"))
        self.estimator = None  # linear ground estimator on the GRU output / last trunk layer
        if "estimator.weight" in sd:
            self.estimator = (sd.pop("estimator.weight"), sd.pop("estimator.bias"))
        self.last_estimate: np.ndarray | None = None  # of the latest call, if an estimator
        if sd:
            raise ValueError(f"unexpected weights {sorted(sd)}")
        self._gru_fused = []
        for w_ih, w_hh, b_ih, b_hh in self.gru:
            n_h = w_hh.shape[1]
            b_x = b_ih.copy()
            b_x[: 2 * n_h] += b_hh[: 2 * n_h]
            self._gru_fused.append((w_ih, w_hh, b_x, b_hh[2 * n_h :].copy()))

    def __call__(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Each numpy call costs ~1-3 µs for vectors this small, more than its arithmetic: the
        # GRU below does 15 calls a layer (biases of r and z pre-summed, sigmoid in place).
        x = obs
        if self._mean is not None:
            x = np.clip((obs - self._mean) * self._scale, -self._clip, self._clip)
            if self._raw is not None:
                x = np.where(self._raw, obs, x)
        feat, h_new = x, h
        if self.gru:
            h_new = np.empty_like(h)
            n_h = h.shape[1]
            for i, (w_ih, w_hh, b_x, b_hn) in enumerate(self._gru_fused):
                gi = w_ih @ feat + b_x  # r, z: b_ih + b_hh; n: b_in
                gh = w_hh @ h[i]
                rz = gi[: 2 * n_h] + gh[: 2 * n_h]
                np.negative(rz, out=rz)  # sigmoid, in place: 1 / (1 + exp(-x))
                np.exp(rz, out=rz)
                rz += 1.0
                np.reciprocal(rz, out=rz)
                n = np.tanh(gi[2 * n_h :] + rz[:n_h] * (gh[2 * n_h :] + b_hn))
                h_new[i] = n + rz[n_h:] * (h[i] - n)  # (1 - z) n + z h
                feat = h_new[i]
            gru_out = feat
            if self.concat:
                feat = np.concatenate([feat, x])
        for w, b in self.trunk:
            feat = self._act(w @ feat + b)
        if self.estimator is not None:
            source = gru_out if self.gru else feat
            self.last_estimate = self.estimator[0] @ source + self.estimator[1]
        return self.head[0] @ feat + self.head[1], h_new
