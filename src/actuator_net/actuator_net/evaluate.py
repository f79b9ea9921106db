"""Score the learned net and the ideal PD against the ground truth on the held-out test split.

    python -m actuator_net.evaluate [--data-dir DIR | --test-file NPZ] [--weights PATH]
        [--json docs/actuator_eval.json] [--plot docs/actuator_eval.png]

Both models see the logged (target, q, q_dot) of every test episode (teacher forcing, as in
Hwangbo et al. 2019) and predict the torque the ground-truth drive applied. Prints one JSON line
(overall and per excitation family; families marked test_only were never in training) and
plots predicted vs ground-truth torque over a stretch of a test-only trot.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from actuator_net.config import load_config
from actuator_net.dataset import Episodes, history_features, ideal_pd_torque, torque_metrics
from actuator_net.excitation import FAMILIES
from actuator_net.net import load_weights
from actuator_net.train import predict
from anymal_sim import constants

PLOT_FAMILY = "ground_trot"
PLOT_JOINTS = ("LF_HFE", "LF_KFE")
PLOT_WINDOW_S = (3.0, 5.0)
WEIGHT_META_KEYS = ("model", "hidden", "linear_skip", "activation", "taps", "val_rmse_nm")


def net_torque(ep: Episodes, weights: str | Path | None) -> tuple[np.ndarray, dict]:
    """Clipped learned-net torques (T, E, 12) for logged episodes, and the weights' metadata."""
    net, taps, meta = load_weights(weights)
    x = history_features(ep, taps)
    tau = predict(net, torch.from_numpy(x.reshape(-1, x.shape[-1]))).numpy()
    tau = np.clip(tau, -constants.TORQUE_LIMIT_NM, constants.TORQUE_LIMIT_NM)
    return tau.reshape(ep.tau_nm.shape), meta


def _rounded(d: dict) -> dict:
    return {k: round(v, 4) for k, v in d.items()}


def evaluate(ep: Episodes, weights: str | Path | None) -> tuple[dict, np.ndarray, np.ndarray]:
    tau_net, meta = net_torque(ep, weights)
    tau_pd = ideal_pd_torque(ep)
    net_all, pd_all = torque_metrics(tau_net, ep.tau_nm), torque_metrics(tau_pd, ep.tau_nm)
    report = {
        "split": "test",
        "samples": int(ep.tau_nm.size),
        "learned_net": _rounded(net_all),
        "ideal_pd": _rounded(pd_all),
        "rmse_ratio_net_over_pd": round(net_all["rmse_nm"] / pd_all["rmse_nm"], 4),
        "per_family": {},
        "weights": {k: meta.get(k) for k in WEIGHT_META_KEYS},
    }
    trained_on = meta.get("data", {}).get("train_families")
    if trained_on is None:  # weights from before the families were recorded
        trained_on = [k for k, f in FAMILIES.items() if f.in_training]
    for name in sorted(set(ep.family.tolist())):
        m = ep.family == name
        report["per_family"][name] = {
            "test_only": name not in trained_on,
            "net_rmse_nm": round(torque_metrics(tau_net[:, m], ep.tau_nm[:, m])["rmse_nm"], 4),
            "pd_rmse_nm": round(torque_metrics(tau_pd[:, m], ep.tau_nm[:, m])["rmse_nm"], 4),
            "net_r2": round(torque_metrics(tau_net[:, m], ep.tau_nm[:, m])["r2"], 4),
        }
    return report, tau_net, tau_pd


def plot(ep: Episodes, tau_net: np.ndarray, tau_pd: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    family = PLOT_FAMILY if PLOT_FAMILY in ep.family else str(ep.family[0])
    env = int(np.nonzero(ep.family == family)[0][0])
    k0, k1 = (round(s / constants.PHYSICS_DT_S) for s in PLOT_WINDOW_S)
    t = np.arange(k0, k1) * constants.PHYSICS_DT_S
    fig, axes = plt.subplots(len(PLOT_JOINTS), 1, figsize=(9, 5.5), sharex=True)
    for ax, name in zip(axes, PLOT_JOINTS, strict=True):
        j = constants.JOINT_NAMES.index(name)
        ax.plot(t, ep.tau_nm[k0:k1, env, j], "k-", lw=2.0, label="ground truth (SEA model)")
        ax.plot(t, tau_net[k0:k1, env, j], "C1--", lw=1.5, label="learned net")
        ax.plot(t, tau_pd[k0:k1, env, j], "C0:", lw=1.5, label="ideal PD (Kp 80, Kd 2)")
        ax.set_ylabel(f"{name} torque [N m]")
        ax.grid(alpha=0.3)
    axes[0].set_title(f"Held-out test trajectory: {family} (motion type not in training)")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default=None, help="YAML (default: package config)")
    parser.add_argument("--data-dir", default=None, help="overrides generate.out_dir")
    parser.add_argument("--test-file", default=None, help="default: DATA_DIR/test*.npz")
    parser.add_argument("--weights", default=None, help="default: the shipped weights")
    parser.add_argument("--json", default=None, help="also write the JSON report here")
    parser.add_argument("--plot", default=None, help="write the torque plot (PNG) here")
    args = parser.parse_args(argv)
    data_dir = Path(args.data_dir or load_config(args.config).generate.out_dir)
    ep = Episodes.load(args.test_file) if args.test_file else Episodes.load_split(data_dir, "test")
    report, tau_net, tau_pd = evaluate(ep, args.weights)
    if args.plot:
        plot(ep, tau_net, tau_pd, Path(args.plot))
        report["plot"] = args.plot
    line = json.dumps(report)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(line)


if __name__ == "__main__":
    main()
