"""Turn logged episodes into per-joint samples (history features -> torque).

The history of a sample never reaches back past the start of its segment: earlier taps repeat the
segment's first sample, exactly what `LearnedActuator` does after a reset, so training and
deployment see the same inputs.

A split is `DIR/<split>.npz` from `actuator_net.generate_data` plus any `DIR/<split>_<name>.npz`
of the same length written by other generators (training/walking_actuator_data.py writes
`<split>_walking.npz`: motions of a walking policy), joined along the episode axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from actuator_net.ideal_pd import IdealPD
from anymal_sim import constants


@dataclass(frozen=True)
class Episodes:
    """Logged split: arrays (T, E, 12) in SI units, `segment_start` (T, E), `family` (E,)."""

    target_rad: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    tau_nm: np.ndarray
    segment_start: np.ndarray
    family: np.ndarray

    @classmethod
    def load(cls, path: str | Path) -> Episodes:
        with np.load(path, allow_pickle=False) as f:
            return cls(**{k: f[k] for k in f.files if k != "meta_json"})

    @classmethod
    def load_split(cls, data_dir: str | Path, split: str) -> Episodes:
        """`split`.npz and every `split`_*.npz in `data_dir`, episodes concatenated."""
        data_dir = Path(data_dir)
        paths = [data_dir / f"{split}.npz", *sorted(data_dir.glob(f"{split}_*.npz"))]
        parts = [cls.load(p) for p in paths]
        steps = {p.tau_nm.shape[0] for p in parts}
        if len(steps) != 1:
            names = [x.name for x in paths]
            raise ValueError(f"{names}: episodes of different lengths {sorted(steps)}")
        return cls(*(np.concatenate([getattr(p, f) for p in parts], axis=1 if f != "family"
                                    else 0) for f in cls.__dataclass_fields__))  # fmt: skip


def history_features(ep: Episodes, taps: tuple[int, ...]) -> np.ndarray:
    """(T, E, 12, 2 len(taps)) float32 net inputs [e(t - taps), qd(t - taps)] (net.py order)."""
    num_steps = ep.tau_nm.shape[0]
    t = np.arange(num_steps)[:, None]
    seg_first = np.maximum.accumulate(np.where(ep.segment_start, t, 0), axis=0)  # (T, E)
    err = (ep.target_rad - ep.q_rad).astype(np.float32)
    vel = ep.qd_rad_s.astype(np.float32)
    out = np.empty((*err.shape, 2 * len(taps)), dtype=np.float32)
    for i, tap in enumerate(taps):
        idx = np.maximum(t - tap, seg_first)[..., None]  # (T, E, 1)
        out[..., i] = np.take_along_axis(err, idx, axis=0)
        out[..., len(taps) + i] = np.take_along_axis(vel, idx, axis=0)
    return out


def ideal_pd_torque(ep: Episodes) -> np.ndarray:
    """Ideal PD (Kp 80, Kd 2, +-80 N m) on the logged states: the baseline (T, E, 12)."""
    shape = ep.tau_nm.shape
    flat = (-1, constants.NUM_JOINTS)
    tau = IdealPD().torques(
        ep.target_rad.reshape(flat).astype(np.float64),
        ep.q_rad.reshape(flat).astype(np.float64),
        ep.qd_rad_s.reshape(flat).astype(np.float64),
    )
    return tau.reshape(shape)


def torque_metrics(pred_nm: np.ndarray, true_nm: np.ndarray) -> dict[str, float]:
    """RMSE (N m), R^2 and max |error| over all samples."""
    pred, true = pred_nm.astype(np.float64).ravel(), true_nm.astype(np.float64).ravel()
    sse = float(np.sum((pred - true) ** 2))
    sst = float(np.sum((true - true.mean()) ** 2))
    return {
        "rmse_nm": float(np.sqrt(sse / true.size)),
        "r2": 1.0 - sse / sst if sst > 0 else float("nan"),
        "max_abs_err_nm": float(np.max(np.abs(pred - true))),
    }
