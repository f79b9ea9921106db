"""Learned ANYdrive model: a Hwangbo-style MLP on a short history of position errors and speeds.

Per joint (one net shared by all 12 joints, as the drives are identical), the input is

    x = [e(t - taps[0]), ..., e(t - taps[-1]), qd(t - taps[0]), ..., qd(t - taps[-1])]

with e = q* - q, taps in physics steps (5 ms), and the output is the joint torque applied during
the current physics step. Input standardization and output scale are stored with the weights in
one .npz (numpy arrays plus a JSON string; loaded with allow_pickle=False, so loading never runs
code). `LearnedActuator` runs all envs x 12 joints as one batch per physics step, with per-env
history that is refilled from the first sample after a reset; with num_envs = 1 it serves the
ROS node, which calls it once per received joint state.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch import nn

from actuator_net.base import check_actuator_inputs
from actuator_net.config import DEFAULT_WEIGHTS
from actuator_net.net_kernel import tanh_inplace
from anymal_sim import constants

ACTIVATIONS = {"softsign": nn.Softsign, "tanh": nn.Tanh, "elu": nn.ELU}
FORMAT_VERSION = 1
# Inputs are clipped to physically impossible magnitudes (never reached in the data) so that
# any finite input gives a finite output: a 1e300 glitch would otherwise overflow float32.
ERROR_LIMIT_RAD = 10.0
VELOCITY_LIMIT_RAD_S = 100.0


class MlpNet(nn.Module):
    """Standardize -> [Linear -> activation] x len(hidden) -> Linear (+ linear skip) -> x scale.

    The optional linear skip (input -> output) carries the drive's mostly linear response
    (delayed PD through the torque loop); the hidden layers then only model the
    nonlinearities (saturation, speed curve, friction), so a small net suffices.
    """

    def __init__(
        self, num_inputs: int, hidden: tuple[int, ...], activation: str, linear_skip: bool = False
    ) -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(
                f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}"
            )
        layers: list[nn.Module] = []
        width = num_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), ACTIVATIONS[activation]()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.layers = nn.Sequential(*layers)
        self.skip = nn.Linear(num_inputs, 1) if linear_skip else None
        self.activation = activation
        self.register_buffer("input_mean", torch.zeros(num_inputs))
        self.register_buffer("input_std", torch.ones(num_inputs))
        self.register_buffer("output_scale", torch.ones(()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(M, num_inputs) features -> (M,) torque in N m (unclipped)."""
        n_taps = x.shape[-1] // 2
        x = torch.cat(
            [
                x[..., :n_taps].clamp(-ERROR_LIMIT_RAD, ERROR_LIMIT_RAD),
                x[..., n_taps:].clamp(-VELOCITY_LIMIT_RAD_S, VELOCITY_LIMIT_RAD_S),
            ],
            -1,
        )
        z = (x - self.input_mean) / self.input_std
        y = self.layers(z) if self.skip is None else self.layers(z) + self.skip(z)
        return y.squeeze(-1) * self.output_scale

    def linears(self) -> list[nn.Linear]:
        return [m for m in self.layers if isinstance(m, nn.Linear)]


def save_weights(path: str | Path, net: MlpNet, taps: tuple[int, ...], meta: dict) -> None:
    """Write `net` and its scaling as plain arrays; `meta` (JSON-able) documents provenance."""
    arrays = {}
    for i, lin in enumerate(net.linears()):
        arrays[f"w{i}"] = lin.weight.detach().numpy().T.astype(np.float32)  # (in, out)
        arrays[f"b{i}"] = lin.bias.detach().numpy().astype(np.float32)
    if net.skip is not None:
        arrays["skip_w"] = net.skip.weight.detach().numpy().T.astype(np.float32)
        arrays["skip_b"] = net.skip.bias.detach().numpy().astype(np.float32)
    arrays["input_mean"] = net.input_mean.numpy().astype(np.float32)
    arrays["input_std"] = net.input_std.numpy().astype(np.float32)
    arrays["output_scale"] = net.output_scale.numpy().astype(np.float32)
    header = {"format_version": FORMAT_VERSION, "taps": list(taps), "activation": net.activation}
    arrays["meta_json"] = np.array(json.dumps({**header, **meta}))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def load_weights(path: str | Path | None = None) -> tuple[MlpNet, tuple[int, ...], dict]:
    """(net, taps, meta) from a file written by `save_weights`; never unpickles anything."""
    path = Path(path) if path is not None else DEFAULT_WEIGHTS
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    meta = json.loads(str(arrays.pop("meta_json")))
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: unsupported format_version {meta.get('format_version')}")
    taps = tuple(int(t) for t in meta["taps"])
    n_layers = sum(1 for k in arrays if k.startswith("w"))
    ws = [arrays[f"w{i}"] for i in range(n_layers)]
    if ws[0].shape[0] != 2 * len(taps) or ws[-1].shape[1] != 1:
        raise ValueError(f"{path}: layer shapes {[w.shape for w in ws]} do not match taps {taps}")
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise ValueError(f"{path}: weights contain NaN or Inf")
    skip = "skip_w" in arrays
    net = MlpNet(2 * len(taps), tuple(w.shape[1] for w in ws[:-1]), meta["activation"], skip)
    with torch.no_grad():
        if skip:
            net.skip.weight.copy_(torch.from_numpy(arrays["skip_w"].T.copy()))
            net.skip.bias.copy_(torch.from_numpy(arrays["skip_b"]))
        for i, lin in enumerate(net.linears()):
            lin.weight.copy_(torch.from_numpy(ws[i].T.copy()))
            lin.bias.copy_(torch.from_numpy(arrays[f"b{i}"]))
        net.input_mean.copy_(torch.from_numpy(arrays["input_mean"]))
        net.input_std.copy_(torch.from_numpy(arrays["input_std"]))
        net.output_scale.copy_(torch.from_numpy(arrays["output_scale"]).reshape(()))
    return net.eval(), taps, meta


class LearnedActuator:
    """The learned net as the actuator of `num_envs` robots (`Actuator` protocol).

    Hot path, all in preallocated float32 buffers. The history is a feature-major ring,
    (2, L, M) for M = num_envs * 12 joints and L = max(taps) + 1: a new sample overwrites one
    row per feature and nothing else moves. Instead of reordering the data, the first layer
    comes in L row permutations, one per ring position (zero rows for ages not in `taps`), and
    BLAS reads the ring as a transposed view. Input standardization is folded into the first
    layer and the output scale into the last, leaving len(hidden) + 1 fused matrix products
    and the activations per physics step.

    Args:
        num_envs: number of robots (1 for the ROS node).
        weights: path of the .npz (default: the shipped weights).
        torque_limit_nm: output clip.

    """

    mujoco_pd_gains: tuple[float, float] | None = None

    def __init__(
        self,
        num_envs: int,
        weights: str | Path | None = None,
        torque_limit_nm: float = constants.TORQUE_LIMIT_NM,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        net, taps, meta = load_weights(weights)
        self.num_envs, self.taps, self.meta = num_envs, taps, meta
        self.torque_limit_nm = torque_limit_nm
        self._act = net.activation
        lins = net.linears()
        m, ring = num_envs * constants.NUM_JOINTS, max(taps) + 1
        with torch.no_grad():
            std, mean, scale = net.input_std, net.input_mean, net.output_scale
            # Layers on raw inputs: W (x - m) / s + b = (W / s) x + (b - W m / s).
            w0 = (lins[0].weight / std).T
            self._w0_by_head = _ring_layouts(w0, taps)
            self._biases = [lins[0].bias - w0.T @ mean] + [lin.bias.clone() for lin in lins[1:]]
            self._weights = [None] + [lin.weight.T.contiguous() for lin in lins[1:]]
            self._weights[-1] = self._weights[-1] * scale
            self._biases[-1] = self._biases[-1] * scale
            self._skip_by_head = None
            if net.skip is not None:
                ws = (net.skip.weight / std).T
                self._skip_by_head = [w * scale for w in _ring_layouts(ws, taps)]
                self._biases[-1] += (net.skip.bias - ws.T @ mean) * scale
        self._ring = np.zeros((2, ring, m), dtype=np.float32)  # [err, vel] x slot x joint
        self._ring_t = torch.from_numpy(self._ring.reshape(2 * ring, m)).T  # (M, 2L) view
        self._head = 0
        self._fresh = np.ones(num_envs, dtype=bool)
        self._limits = np.array([ERROR_LIMIT_RAD, VELOCITY_LIMIT_RAD_S])[:, None]
        self._new = np.empty((2, m))
        self._h = [torch.empty(m, b.shape[0]) for b in self._biases]
        self._tmp = [torch.empty(m, b.shape[0]) for b in self._biases[:-1]]
        self._skip_out = torch.empty(m, 1)

    def reset(self, env_ids: np.ndarray) -> None:
        """Clear the history of `env_ids`; their next sample fills it (steady-state start)."""
        self._fresh[np.asarray(env_ids, dtype=np.int64)] = True

    def torques(
        self, joint_targets_rad: np.ndarray, joint_pos_rad: np.ndarray, joint_vel_rad_s: np.ndarray
    ) -> np.ndarray:
        """Torques (N, 12) in N m for this physics step; always finite and within the limit."""
        check_actuator_inputs(
            joint_targets_rad, joint_pos_rad, joint_vel_rad_s, num_envs=self.num_envs
        )
        self._push(joint_targets_rad, joint_pos_rad, joint_vel_rad_s)
        tau = self._forward().numpy().reshape(self.num_envs, constants.NUM_JOINTS)
        lim = self.torque_limit_nm
        return np.clip(tau, -lim, lim, dtype=np.float64)

    def _push(self, target: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        """Write the new sample over the oldest ring slot (fresh envs: over every slot)."""
        new = self._new
        np.subtract(target, q, out=new[0].reshape(q.shape))
        new[1] = qd.reshape(-1)
        np.clip(new, -self._limits, self._limits, out=new)
        self._head = (self._head + 1) % self._ring.shape[1]
        self._ring[:, self._head] = new
        if self._fresh.any():
            ids = np.nonzero(self._fresh)[0]
            cols = (ids[:, None] * constants.NUM_JOINTS + np.arange(constants.NUM_JOINTS)).ravel()
            self._ring[:, :, cols] = new[:, None, cols]
            self._fresh[:] = False

    def _forward(self) -> torch.Tensor:
        """(M, 1) torques from the ring: one addmm per layer (+1 for the skip), activations.

        No autograd state is involved (all weights are plain tensors), so no inference-mode
        context is needed on this path.
        """
        x, head, last = self._ring_t, self._head, len(self._biases) - 1
        for i, (b, h) in enumerate(zip(self._biases, self._h, strict=True)):
            if i == 0:
                torch.addmm(b, x, self._w0_by_head[head], out=h)
            elif i < last or self._skip_by_head is None:
                torch.addmm(b, x, self._weights[i], out=h)
            else:  # last layer + linear skip from the raw ring: out = (b + ring Ws) + x W
                torch.addmm(b, self._ring_t, self._skip_by_head[head], out=self._skip_out)
                torch.addmm(self._skip_out, x, self._weights[i], out=h)
            if i < last:
                _activate_(h, self._act, self._tmp[i])
            x = h
        return x


class DeviceLearnedActuator(LearnedActuator):
    """The same fused net with its history ring on a torch device (`device`): joint states in
    and torques out as tensors, nothing copied to the host. The actuator of the device-resident
    env (`EnvConfig.arrays: torch`, docs/GPU.md); the math is `LearnedActuator`'s.
    """

    takes_tensors = True

    def __init__(
        self,
        num_envs: int,
        device: str = "cpu",
        weights: str | Path | None = None,
        torque_limit_nm: float = constants.TORQUE_LIMIT_NM,
    ) -> None:
        super().__init__(num_envs, weights, torque_limit_nm)
        dev = self.device = torch.device(device)
        self._w0_by_head = [w.to(dev) for w in self._w0_by_head]
        self._biases = [b.to(dev) for b in self._biases]
        self._weights = [None if w is None else w.to(dev) for w in self._weights]
        if self._skip_by_head is not None:
            self._skip_by_head = [w.to(dev) for w in self._skip_by_head]
        self._ring = torch.zeros(self._ring.shape, device=dev)
        self._ring_t = self._ring.reshape(-1, self._ring.shape[2]).T
        self._limits = torch.as_tensor(self._limits, dtype=torch.float32, device=dev)
        self._h = [h.to(dev) for h in self._h]
        self._tmp = [t.to(dev) for t in self._tmp]
        self._skip_out = self._skip_out.to(dev)

    def torques(
        self,
        joint_targets_rad: torch.Tensor,
        joint_pos_rad: torch.Tensor,
        joint_vel_rad_s: torch.Tensor,
    ) -> torch.Tensor:
        """Torques (N, 12) in N m as a float32 tensor on the device; finite and within limit."""
        shape = (self.num_envs, constants.NUM_JOINTS)
        for x in (joint_targets_rad, joint_pos_rad, joint_vel_rad_s):
            if tuple(x.shape) != shape:
                raise ValueError(f"actuator inputs must have shape {shape}, got {tuple(x.shape)}")
        self._push(joint_targets_rad, joint_pos_rad, joint_vel_rad_s)
        lim = self.torque_limit_nm
        return self._forward().reshape(shape).clamp(-lim, lim)

    def _push(self, target: torch.Tensor, q: torch.Tensor, qd: torch.Tensor) -> None:
        new = torch.stack([(target - q).reshape(-1), qd.reshape(-1)]).to(torch.float32)
        new = torch.minimum(torch.maximum(new, -self._limits), self._limits)
        self._head = (self._head + 1) % self._ring.shape[1]
        self._ring[:, self._head] = new
        if self._fresh.any():
            ids = np.nonzero(self._fresh)[0]
            cols = (ids[:, None] * constants.NUM_JOINTS + np.arange(constants.NUM_JOINTS)).ravel()
            cols = torch.as_tensor(cols, device=self.device)
            self._ring[:, :, cols] = new[:, None, cols]
            self._fresh[:] = False


def _ring_layouts(w: torch.Tensor, taps: tuple[int, ...]) -> list[torch.Tensor]:
    """Per ring position, `w` (rows: err taps then vel taps) re-laid onto the ring's rows.

    Ring row f * L + slot holds feature f (0 err, 1 vel) of the sample written at `slot`; with
    the newest sample at `head`, age a sits at slot (head - a) mod L. Ages not in taps get zeros.
    """
    ring, n_taps = max(taps) + 1, len(taps)
    layouts = []
    for head in range(ring):
        out = torch.zeros(2 * ring, w.shape[1])
        for f in range(2):
            for i, age in enumerate(taps):
                out[f * ring + (head - age) % ring] = w[f * n_taps + i]
        layouts.append(out)
    return layouts


def _activate_(h: torch.Tensor, activation: str, tmp: torch.Tensor) -> None:
    """In-place activation (same functions as `ACTIVATIONS`)."""
    if activation == "tanh" and h.is_cuda:
        torch.tanh_(h)
    elif activation == "tanh":
        # numpy and torch evaluate float32 tanh with scalar code without AVX-512 (145 µs for
        # 3072 x 16 here); the compiled rational form vectorizes (17 µs, within 4e-7)
        tanh_inplace(h.numpy().reshape(-1))
    elif activation == "elu":
        torch.nn.functional.elu_(h)
    else:  # softsign: h / (1 + |h|)
        torch.abs(h, out=tmp).add_(1.0)
        h.div_(tmp)
