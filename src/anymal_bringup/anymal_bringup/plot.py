"""The slip-test figures: commanded vs actual velocity with friction shading, and foot slip;
the gait figure beside it (`<name>_gait.png`).

A policy with a ground estimator adds a panel: its estimate μ̂ beside the μ in force.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from anymal_bringup.bag_data import BagData  # noqa: E402
from anymal_bringup.gait import GaitSeries, joint_index, replay  # noqa: E402
from anymal_bringup.scoring import policy_steps  # noqa: E402
from anymal_sim import constants  # noqa: E402
from anymal_sim.message_layouts import CONTACT_SLIP  # noqa: E402


def _shade(ax: plt.Axes, summary: dict, label: bool = False) -> None:
    cmap = plt.get_cmap("YlOrBr_r")
    for seg in summary["segments"]:
        mu = seg["mujoco_mu"]
        color = cmap(min(max(mu, 0.0), 1.0) * 0.8) if np.isfinite(mu) else "0.9"
        ax.axvspan(seg["start_s"], seg["end_s"], color=color, alpha=0.35, lw=0)
        if label:
            ax.text(
                seg["start_s"] + 0.1, 1.0, f"mu {mu:.2f}", transform=ax.get_xaxis_transform(),
                va="top", fontsize=7,
            )  # fmt: skip


def plot_run(data: BagData, summary: dict, path: str | Path) -> Path:
    """Write the PNG: vx, vy, wz (commanded dashed, actual solid), foot slip (, μ̂ vs μ)."""
    steps = policy_steps(data)
    mu_hat = data.estimate.get("mu")
    rows = 4 if mu_hat is None else 5
    fig, axes = plt.subplots(
        rows, 1, figsize=(11, 9 + 2 * (rows - 4)), sharex=True, constrained_layout=True
    )
    labels = (("v_x [m/s]", 0, steps.lin_vel_b), ("v_y [m/s]", 1, steps.lin_vel_b))
    for ax, (name, i, actual) in zip(axes[:2], labels):
        _shade(ax, summary, label=(i == 0))
        ax.plot(steps.t_s, steps.command[:, i], "k--", lw=1.2, label="command")
        ax.plot(steps.t_s, actual[:, i], "C0", lw=1.0, label="actual (odometry)")
        ax.set_ylabel(name)
    axes[0].legend(loc="lower right", fontsize=8)
    ax = axes[2]
    _shade(ax, summary)
    ax.plot(steps.t_s, steps.command[:, 2], "k--", lw=1.2)
    ax.plot(steps.t_s, steps.ang_vel_b[:, 2], "C2", lw=1.0)
    ax.set_ylabel("w_z [rad/s]")
    ax = axes[3]
    _shade(ax, summary)
    if data.contacts.shape[0] == data.state_ns.size and data.contacts.size:
        t = data.state_ns * 1e-9
        slip = data.contacts[:, CONTACT_SLIP]
        for j, foot in enumerate(constants.FOOT_NAMES):
            ax.plot(t, slip[:, j], lw=0.6, label=foot)
        ax2 = ax.twinx()
        ax2.plot(t, np.cumsum(slip.sum(axis=1)) * constants.PHYSICS_DT_S, "k", lw=1.2)
        ax2.set_ylabel("cumulative slip [m]")
        ax.legend(loc="upper left", fontsize=7, ncol=4)
    ax.set_ylabel("foot slip speed [m/s]")
    if mu_hat is not None:
        ax = axes[4]
        _shade(ax, summary)
        true_t = [s["start_s"] for s in summary["segments"]] + [summary["segments"][-1]["end_s"]]
        true_mu = [s["mujoco_mu"] for s in summary["segments"]]
        ax.stairs(true_mu, true_t, color="k", lw=1.2, label="mu in force (sim)")
        ax.plot(data.estimate_ns * 1e-9, mu_hat, "C3", lw=1.0, label="mu_hat (policy estimate)")
        ax.set_ylabel("friction mu")
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("sim time [s]")
    for t_fall in (t * 1e-9 for t, r in data.resets if r in ("fall", "diverged")):
        for a in axes:
            a.axvline(t_fall, color="r", lw=1.0)
    fig.suptitle(
        f"slip test: return {summary['return']:.2f} ({summary['return_per_20s']:.2f} / 20 s), "
        f"tracking error {summary['mean_tracking_error_m_s']:.3f} m/s, {summary['falls']} falls"
    )
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    if summary.get("gait") and "error" not in summary["gait"]:  # also <name>_gait.png
        plot_gait(replay(data), summary["gait"], summary, path.with_name(f"{path.stem}_gait.png"))
    return path


def plot_gait(
    series: GaitSeries, gait: dict[str, object], summary: dict, path: str | Path
) -> Path:
    """One figure: base height, hip/knee angles, foot heights with stance, slip (cumulative)."""
    nom = gait["nominal"]
    t = series.t_s
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True, constrained_layout=True)
    ax = axes[0]
    _shade(ax, summary, label=True)
    ax.plot(t, series.base_height_m, "C0", lw=1.0, label="base")
    ax.axhline(nom["base_height_m"], color="k", ls="--", lw=1.0, label="nominal stance")
    ax.set_ylabel("base height [m]")
    ax.legend(loc="lower right", fontsize=7)
    ax = axes[1]
    _shade(ax, summary)
    for name, color in (("LF_HFE", "C0"), ("LF_KFE", "C1"), ("LH_HFE", "C2"), ("LH_KFE", "C3")):
        ax.plot(t, series.joint_pos_rad[:, joint_index(name)], color, lw=0.7, label=name)
        nominal = constants.DEFAULT_JOINT_POS_RAD[joint_index(name)]
        ax.axhline(nominal, color=color, ls="--", lw=0.8)
    ax.set_ylabel("joint angle [rad]")
    ax.legend(loc="lower right", fontsize=7, ncol=4)
    ax = axes[2]
    _shade(ax, summary)
    for k, foot in enumerate(constants.FOOT_NAMES):
        ax.plot(t, series.foot_height_m[:, k], lw=0.7, label=foot)
    ax.set_ylabel("foot height [m]")
    ax.legend(loc="upper right", fontsize=7, ncol=4)
    ax = axes[3]
    _shade(ax, summary)
    if series.stance is not None:
        dt = constants.PHYSICS_DT_S
        centre = np.where(series.stance, series.centre_slip_m_s, 0).sum(axis=1)
        contact = np.where(series.stance, series.contact_slip_m_s, 0).sum(axis=1)
        ax.plot(t, np.cumsum(centre) * dt, "k", lw=1.0, label="foot centre (reward, /contacts)")
        ax.plot(t, np.cumsum(contact) * dt, "C3", lw=1.2, label="contact point")
        ax.legend(loc="upper left", fontsize=7)
    ax.set_ylabel("cumulative slip, 4 feet [m]")
    ax.set_xlabel("sim time [s]")
    fig.suptitle("gait: base height, joint angles (dashed: nominal stance), feet, slip")
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
