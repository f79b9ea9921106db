"""The exported actor on numpy arrays, as one numba-compiled call: the controller's 50 Hz path.

For a batch of one, TorchScript spends most of its time dispatching ~20 tiny ops (about 75 µs
per call alone, 3x that next to four other processes on two cores), and the same arithmetic as
numpy calls still costs ~1-3 µs per call for ~50 calls. `_actor_kernel` is the whole forward
pass (normalizer, GRU layers, MLP, head, estimator) in one compiled function: ~14 µs instead of
~60 µs in process on a 2-core AVX2 machine (docs/ROS.md, "The tick on a slower machine"). The
weights come from the TorchScript module itself, and `DeployedPolicy` only uses this path after
checking that it reproduces the TorchScript outputs and GRU states on a test sequence, so the
.pt file stays the single source of truth.

Equations (PyTorch's GRU, gate order r, z, n):
    r = σ(W_ir x + b_ir + W_hr h + b_hr),  z = σ(W_iz x + b_iz + W_hz h + b_hz)
    n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn)),  h' = (1 − z) ⊙ n + z ⊙ h
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from anymal_sim.compiled import njit_cached

ACTIVATION_CODES = {"elu": 0, "relu": 1, "tanh": 2}
# Reassociation lets LLVM vectorize the dot products; no "no NaN/inf" flag, so a non-finite
# input still gives a non-finite output (which the node turns into its safe state).
_FAST_MATH = {"contract", "reassoc", "nsz", "arcp"}


@numba.njit(fastmath=_FAST_MATH, inline="always")
def _affine(w, b, x, out):  # noqa: ANN001, ANN202 - numba kernel
    """Write w @ x + b into out."""
    for i in range(w.shape[0]):
        s = b[i]
        for j in range(w.shape[1]):
            s += w[i, j] * x[j]
        out[i] = s


@njit_cached(fastmath=_FAST_MATH)
def _actor_kernel(  # noqa: ANN001, ANN202, PLR0913 - numba kernel: plain arrays in, arrays out
    obs, h, mean, scale, clip, raw, n_gru, w_ih, w_hh, b_x, b_hn, concat,
    trunk_w, trunk_b, activation, head_w, head_b, est_w, est_b, out_action, out_h, out_est,
):  # fmt: skip
    """One forward pass; writes out_action (A,), out_h (layers, H) and out_est (K,)."""
    x = np.empty(obs.shape[0])
    for i in range(obs.shape[0]):
        v = min(max((obs[i] - mean[i]) * scale[i], -clip), clip)
        x[i] = obs[i] if raw[i] else v
    feat = x
    n_h = h.shape[1]
    for layer in range(n_gru):
        gi = np.empty(3 * n_h)  # r, z: b_ih + b_hh summed at load; n: b_in
        gh = np.empty(3 * n_h)
        _affine(w_ih[layer], b_x[layer], feat, gi)
        for i in range(3 * n_h):
            s = 0.0
            for j in range(n_h):
                s += w_hh[layer][i, j] * h[layer, j]
            gh[i] = s
        for k in range(n_h):
            r = 1.0 / (1.0 + np.exp(-(gi[k] + gh[k])))
            z = 1.0 / (1.0 + np.exp(-(gi[n_h + k] + gh[n_h + k])))
            n = np.tanh(gi[2 * n_h + k] + r * (gh[2 * n_h + k] + b_hn[layer][k]))
            out_h[layer, k] = n + z * (h[layer, k] - n)  # (1 - z) n + z h
        feat = out_h[layer].copy()
    gru_out = feat
    if concat:
        feat = np.concatenate((feat, x))
    for layer in range(len(trunk_w)):
        y = np.empty(trunk_w[layer].shape[0])
        _affine(trunk_w[layer], trunk_b[layer], feat, y)
        for i in range(y.shape[0]):
            if activation == 0:
                y[i] = y[i] if y[i] > 0.0 else np.expm1(y[i])
            elif activation == 1:
                y[i] = max(y[i], 0.0)
            else:
                y[i] = np.tanh(y[i])
        feat = y
    _affine(head_w, head_b, feat, out_action)
    if est_w.shape[0]:
        _affine(est_w, est_b, gru_out if n_gru else feat, out_est)


def _c64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


class NumpyActor:
    """Deterministic actor: (raw obs (D,), h (layers, H)) -> (action (A,), h_new), float64."""

    def __init__(self, module: Any, metadata: dict[str, Any]) -> None:
        """Read the weights of an exported TorchScript actor; ValueError if the layout is new."""
        cfg = metadata.get("model_config") or {}
        activation = cfg.get("activation", "elu")
        if activation not in ACTIVATION_CODES:
            raise ValueError(f"activation {activation!r} has no numpy version")
        self._activation = ACTIVATION_CODES[activation]
        sd = {k: v.detach().cpu().double().numpy() for k, v in module.state_dict().items()}
        self.concat = metadata["algo"] == "ppo-rnn-concat"
        self._mean = self._scale = self._raw = None
        self._clip = np.inf
        if "normalizer.mean" in sd:
            self._mean = _c64(sd.pop("normalizer.mean"))
            std = np.sqrt(sd.pop("normalizer.var"))
            self._scale = _c64(1.0 / (std + float(module.normalizer.eps)))
            self._clip = float(module.normalizer.clip)
            raw = sd.pop("normalizer.raw", None)  # exports before the raw height scan have none
            if raw is not None:
                self._raw = np.ascontiguousarray(raw.astype(np.bool_))
            sd.pop("normalizer.count", None)
        gru = metadata.get("gru")
        w_ih, w_hh, b_x, b_hn = [], [], [], []
        for i in range(gru["layers"] if gru else 0):
            wi, wh = sd.pop(f"memory.weight_ih_l{i}"), sd.pop(f"memory.weight_hh_l{i}")
            bi, bh = sd.pop(f"memory.bias_ih_l{i}"), sd.pop(f"memory.bias_hh_l{i}")
            n_h = wh.shape[1]
            bias = bi.copy()
            bias[: 2 * n_h] += bh[: 2 * n_h]
            w_ih.append(_c64(wi)), w_hh.append(_c64(wh))
            b_x.append(_c64(bias)), b_hn.append(_c64(bh[2 * n_h :]))
        self.num_gru_layers = len(w_ih)
        # numba wants every layer tuple non-empty: an MLP passes one unused placeholder
        empty2, empty1 = np.zeros((0, 0)), np.zeros(0)
        self._gru = (
            tuple(w_ih) or (empty2,), tuple(w_hh) or (empty2,),
            tuple(b_x) or (empty1,), tuple(b_hn) or (empty1,),
        )  # fmt: skip
        trunk_w, trunk_b = [], []
        i = 0
        while f"trunk.{i}.weight" in sd:
            trunk_w.append(_c64(sd.pop(f"trunk.{i}.weight")))
            trunk_b.append(_c64(sd.pop(f"trunk.{i}.bias")))
            i += 2  # Linear, activation, Linear, ...
        if not trunk_w:
            raise ValueError("actor has no MLP trunk")
        self._trunk = (tuple(trunk_w), tuple(trunk_b))
        self.head = (_c64(sd.pop("mean_head.weight")), _c64(sd.pop("mean_head.bias")))
        obs_dim = w_ih[0].shape[1] if w_ih else trunk_w[0].shape[1]
        if self._mean is None:  # no normalizer: the identity
            self._mean, self._scale = np.zeros(obs_dim), np.ones(obs_dim)
        if self._raw is None:
            self._raw = np.zeros(obs_dim, dtype=np.bool_)
        # linear ground estimator on the GRU output / last trunk layer
        self._estimator = (np.zeros((0, 1)), empty1)
        self.has_estimator = "estimator.weight" in sd
        if self.has_estimator:
            self._estimator = (_c64(sd.pop("estimator.weight")), _c64(sd.pop("estimator.bias")))
        self.last_estimate: np.ndarray | None = None  # of the latest call, if an estimator
        if sd:
            raise ValueError(f"unexpected weights {sorted(sd)}")

    def __call__(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        action = np.empty(self.head[0].shape[0])
        h_new = np.empty_like(h) if self.num_gru_layers else h
        estimate = np.empty(self._estimator[0].shape[0])
        _actor_kernel(
            _c64(obs), _c64(h), self._mean, self._scale, self._clip, self._raw,
            self.num_gru_layers, *self._gru, self.concat, *self._trunk, self._activation,
            *self.head, *self._estimator, action, h_new, estimate,
        )  # fmt: skip
        if self.has_estimator:
            self.last_estimate = estimate
        return action, h_new
