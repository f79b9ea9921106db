"""Gait metrics per friction segment, from a bag: how the robot walks, not only how well it tracks.

The recorded state (joint positions and velocities, odometry pose and twist) is replayed
through MuJoCo kinematics (`mj_kinematics`, `mj_comVel`; nothing simulated) to get each foot's
centre position and velocity and its shank's angular velocity; stance comes from the recorded
foot normal forces (/contacts, > CONTACT_FORCE_THRESHOLD_N, debounced by MIN_PHASE_S). Per
segment:

- base height (m above z = 0; flat ground), hip flexion (HFE) and knee (KFE) angles, front and
  hind legs (mean and range), next to the nominal standing pose;
- foot clearance: the highest point of the foot sphere (above z = 0) in each swing phase that
  starts and ends inside the segment, averaged over swings and feet;
- duty factor (stance fraction) and stride frequency (touchdowns per foot per second);
- foot slip at the contact point (v_centre + omega x (p_contact - p_centre), xy) and, for
  comparison, the foot centre's xy speed that /contacts and the reward use; a foot rolling with
  its shank moves its centre without slipping. Both as mean stance speed and distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from anymal_bringup.bag_data import BagData
from anymal_sim import constants
from anymal_sim.message_layouts import CONTACT_FORCE
from anymal_sim.model import build_model
from anymal_sim.world_readings import contact_point_slip_xy

FRONT_LEGS, HIND_LEGS = ("LF", "RF"), ("LH", "RH")
# Contact chatter: a foot's normal force crosses the 1 N threshold on and off for a few steps at
# touchdown and lift-off (the 30 s default slip test read 24 "strides" per second without this).
# Swing gaps and stance blips shorter than this are merged into the surrounding phase.
MIN_PHASE_S: float = 0.03


@dataclass
class GaitSeries:
    """Physics-rate series (index = joint-state message): the inputs of the metrics."""

    t_s: np.ndarray  # (N,)
    base_height_m: np.ndarray  # (N,)
    joint_pos_rad: np.ndarray  # (N, 12) JOINT_NAMES order
    foot_height_m: np.ndarray  # (N, 4) lowest point of each foot sphere above z = 0
    stance: np.ndarray | None  # (N, 4) bool, None if the bag has no contact forces
    centre_slip_m_s: np.ndarray  # (N, 4) foot centre xy speed (all samples)
    contact_slip_m_s: np.ndarray  # (N, 4) contact point xy speed (all samples)


def joint_index(name: str) -> int:
    """Index of joint `name` in constants.JOINT_NAMES."""
    return constants.JOINT_NAMES.index(name)


def _latest(stamps: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.clip(np.searchsorted(stamps, t, side="right") - 1, 0, stamps.size - 1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where `mask` is True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]))


def debounce(stance: np.ndarray, min_steps: int) -> np.ndarray:
    """(N, 4) stance with swing gaps, then stance blips, shorter than `min_steps` removed."""
    out = np.array(stance, dtype=bool)
    for k in range(out.shape[1]):
        col = out[:, k]
        for a, b in _runs(~col):
            if b - a < min_steps and a > 0 and b < col.size:
                col[a:b] = True
        for a, b in _runs(col):
            if b - a < min_steps:
                col[a:b] = False
    return out


def replay(data: BagData, model: mujoco.MjModel | None = None) -> GaitSeries:
    """Replay the bag's states through kinematics (see the module docstring)."""
    m = model if model is not None else build_model()
    d = mujoco.MjData(m)
    qpos_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in constants.JOINT_NAMES])
    dof_adr = np.array([m.jnt_dofadr[m.joint(n).id] for n in constants.JOINT_NAMES])
    sites = [m.site(f).id for f in constants.FOOT_NAMES]
    radius = float(m.geom(constants.FOOT_NAMES[0]).size[0])
    n = data.state_ns.size
    oi = _latest(data.odom_ns, data.state_ns)
    has_quat = len(data.quat_wxyz) == len(data.odom_ns)
    foot_z = np.zeros((n, 4))
    v_centre, omega = np.zeros((n, 4, 3)), np.zeros((n, 4, 3))
    rot, res = np.zeros(9), np.zeros(6)
    for i in range(n):
        j = oi[i]
        quat = data.quat_wxyz[j] if has_quat else np.array([1.0, 0.0, 0.0, 0.0])
        d.qpos[0:3], d.qpos[3:7] = data.pos_w[j], quat / np.linalg.norm(quat)
        d.qpos[qpos_adr] = data.q[i]
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])
        d.qvel[0:3] = rot.reshape(3, 3) @ data.lin_vel_b[j]  # free joint: world linear velocity
        d.qvel[3:6] = data.ang_vel_b[j]  # ... and body-frame angular velocity
        d.qvel[dof_adr] = data.qd[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        for k, s in enumerate(sites):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, s, res, 0)
            omega[i, k], v_centre[i, k] = res[0:3], res[3:6]
            foot_z[i, k] = d.site_xpos[s, 2] - radius
    stance = None
    if data.contacts.shape[0] == n and n:
        raw = data.contacts[:, CONTACT_FORCE] > constants.CONTACT_FORCE_THRESHOLD_N
        stance = debounce(raw, round(MIN_PHASE_S / constants.PHYSICS_DT_S))
    return GaitSeries(
        t_s=data.state_ns * 1e-9,
        base_height_m=data.pos_w[oi, 2].copy(),
        joint_pos_rad=data.q.copy(),
        foot_height_m=foot_z,
        stance=stance,
        centre_slip_m_s=np.linalg.norm(v_centre[:, :, 0:2], axis=2),
        contact_slip_m_s=np.linalg.norm(contact_point_slip_xy(v_centre, omega, radius), axis=2),
    )


def nominal_stance(model: mujoco.MjModel | None = None) -> dict[str, float]:
    """The default standing pose: its joint angles and the base height at which it touches."""
    m = model if model is not None else build_model()
    d = mujoco.MjData(m)
    d.qpos[0:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # qpos0 has the base at spawn height
    for name, value in zip(constants.JOINT_NAMES, constants.DEFAULT_JOINT_POS_RAD):
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_kinematics(m, d)
    radius = float(m.geom(constants.FOOT_NAMES[0]).size[0])
    lowest = min(d.site_xpos[m.site(f).id, 2] for f in constants.FOOT_NAMES)
    q = constants.DEFAULT_JOINT_POS_RAD
    return {
        "base_height_m": float(radius - lowest),
        "hip_flexion_front_rad": float(q[joint_index("LF_HFE")]),
        "hip_flexion_hind_rad": float(q[joint_index("LH_HFE")]),
        "knee_front_rad": float(q[joint_index("LF_KFE")]),
        "knee_hind_rad": float(q[joint_index("LH_KFE")]),
    }


def _angles(q: np.ndarray, kind: str, legs: tuple[str, ...]) -> tuple[float, float]:
    """(mean, mean over legs of max - min) of one joint kind on `legs`."""
    cols = q[:, [joint_index(f"{leg}_{kind}") for leg in legs]]
    return float(cols.mean()), float((cols.max(axis=0) - cols.min(axis=0)).mean())


def segment_metrics(
    s: GaitSeries, start_s: float, end_s: float, dt_s: float = constants.PHYSICS_DT_S
) -> dict[str, float | None]:
    """The gait metrics of the samples with start_s <= t < end_s."""
    sel = (s.t_s >= start_s - 1e-9) & (s.t_s < end_s - 1e-9)
    if not sel.any():
        return {}
    q = s.joint_pos_rad[sel]
    out: dict[str, float | None] = {"base_height_m": float(s.base_height_m[sel].mean())}
    for name, kind in (("hip_flexion", "HFE"), ("knee", "KFE")):
        for part, legs in (("front", FRONT_LEGS), ("hind", HIND_LEGS)):
            out[f"{name}_{part}_rad"], out[f"{name}_{part}_range_rad"] = _angles(q, kind, legs)
    keys = ("duty_factor", "stride_frequency_hz", "foot_clearance_m", "centre_slip_m_s",
            "contact_slip_m_s", "centre_slip_m", "contact_slip_m")  # fmt: skip
    if s.stance is None:
        return {**out, **dict.fromkeys(keys)}
    stance, height = s.stance[sel], s.foot_height_m[sel]
    duration = sel.sum() * dt_s
    touchdowns, clearances = 0, []
    for k in range(4):
        swings = _runs(~stance[:, k])
        for a, b in swings:
            if a > 0 and b < stance.shape[0]:  # a complete swing: lift-off and touchdown seen
                clearances.append(float(height[a:b, k].max()))
        touchdowns += sum(1 for a, _b in _runs(stance[:, k]) if a > 0)
    centre = np.where(stance, s.centre_slip_m_s[sel], 0.0)
    contact = np.where(stance, s.contact_slip_m_s[sel], 0.0)
    n_stance = max(int(stance.sum()), 1)
    return {
        **out,
        "duty_factor": float(stance.mean()),
        "stride_frequency_hz": touchdowns / 4 / duration,
        "foot_clearance_m": float(np.mean(clearances)) if clearances else None,
        "centre_slip_m_s": float(centre.sum() / n_stance),
        "contact_slip_m_s": float(contact.sum() / n_stance),
        "centre_slip_m": float(centre.sum() * dt_s),
        "contact_slip_m": float(contact.sum() * dt_s),
    }


# The first second is the robot settling from the spawn pose, not walking.
WALKING_AFTER_S: float = 1.0


def walking_metrics(s: GaitSeries, after_s: float = WALKING_AFTER_S) -> dict[str, object]:
    """Whole-run figures after `after_s`: base height median and 10th/90th percentiles (m),
    each foot's mean stance slip at the contact point (m/s, FOOT_NAMES order) and their mean, and
    the share of the time each foot is down.
    """
    sel = s.t_s >= after_s - 1e-9
    if not sel.any():
        return {}
    h = s.base_height_m[sel]
    out: dict[str, object] = {
        "after_s": after_s,
        "base_height_median_m": float(np.median(h)),
        "base_height_p10_m": float(np.percentile(h, 10)),
        "base_height_p90_m": float(np.percentile(h, 90)),
        "stance_contact_slip_per_foot_m_s": None,
        "stance_contact_slip_m_s": None,
        "stance_fraction_per_foot": None,
    }
    if s.stance is not None:
        stance, slip = s.stance[sel], s.contact_slip_m_s[sel]
        # a foot that is almost never down is a leg held up: a walk on three legs (V12)
        out["stance_fraction_per_foot"] = [float(x) for x in stance.mean(0)]
        per_foot = [
            float(slip[stance[:, k], k].mean()) if stance[:, k].any() else None for k in range(4)
        ]
        out["stance_contact_slip_per_foot_m_s"] = per_foot
        known = [v for v in per_foot if v is not None]
        out["stance_contact_slip_m_s"] = float(np.mean(known)) if known else None
    return out


def gait_summary(
    data: BagData, segments: list[tuple[float, float]], series: GaitSeries | None = None
) -> dict[str, object] | None:
    """{"nominal": ..., "segments": [metrics per (start_s, end_s)]}; None without states."""
    if data.state_ns.size == 0 or data.odom_ns.size == 0:
        return None
    try:  # a gait problem must not cost the run its summary
        series = series if series is not None else replay(data)
    except (ValueError, IndexError) as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}
    return {
        "nominal": nominal_stance(),
        "segments": [segment_metrics(series, a, b) for a, b in segments],
        "walking": walking_metrics(series),
    }


def format_gait(gait: dict[str, object] | None, segments: list[dict]) -> str:
    """One line per segment: height, knee angles, clearance, duty, stride rate, slip."""
    if not gait:
        return "gait: no joint states or odometry"
    if "error" in gait:
        return f"gait: not computed ({gait['error']})"
    nom = gait["nominal"]
    head = (f"{'segment [s]':>15} {'h m':>5} {'kneeF':>6} {'kneeH':>6} {'clr cm':>6} "
            f"{'duty':>5} {'str Hz':>6} {'slip c/ctr m/s':>15}")  # fmt: skip
    lines = [head, "-" * len(head)]
    lines.append(
        f"{'nominal stance':>15} {nom['base_height_m']:5.3f} {nom['knee_front_rad']:+6.2f} "
        f"{nom['knee_hind_rad']:+6.2f}"
    )

    def f(v: float | None, fmt: str, scale: float = 1.0) -> str:
        return format(v * scale, fmt) if v is not None else "-".rjust(len(format(0.0, fmt)))

    for seg, g in zip(segments, gait["segments"]):
        if not g:
            continue
        lines.append(
            f"{seg['start_s']:6.2f}-{seg['end_s']:6.2f}  {g['base_height_m']:5.3f} "
            f"{g['knee_front_rad']:+6.2f} {g['knee_hind_rad']:+6.2f} "
            f"{f(g['foot_clearance_m'], '6.1f', 100)} {f(g['duty_factor'], '5.2f')} "
            f"{f(g['stride_frequency_hz'], '6.2f')} {f(g['contact_slip_m_s'], '7.3f')}/"
            f"{f(g['centre_slip_m_s'], '7.3f')}"
        )
    w = gait.get("walking") or {}
    if w:
        feet = w["stance_contact_slip_per_foot_m_s"]
        slip = "-" if feet is None else " / ".join(f(v, ".3f") for v in feet)
        legs = "/".join(n.removesuffix("_FOOT") for n in constants.FOOT_NAMES)
        lines.append(
            f"after {w['after_s']:.0f} s: base height median {w['base_height_median_m']:.3f} m "
            f"(p10-p90 {w['base_height_p10_m']:.3f}-{w['base_height_p90_m']:.3f}), stance slip "
            f"at the contact point {legs} {slip} m/s"
        )
        down = w.get("stance_fraction_per_foot")
        if down is not None:
            lines.append(f"time each foot is down {legs} " + " / ".join(f"{x:.2f}" for x in down))
            limit = constants.HELD_UP_FOOT_DOWN_FRACTION
            held = [
                n.removesuffix("_FOOT") for n, x in zip(constants.FOOT_NAMES, down) if x < limit
            ]
            if held:
                lines.append(f"warning: {', '.join(held)} down < {limit:.0%} of the time: the "
                             "robot walks on three legs")  # fmt: skip
    return "\n".join(lines)
