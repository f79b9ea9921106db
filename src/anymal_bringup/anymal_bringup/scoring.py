"""Scoring a run from its bag: the training env's reward per policy step, per-segment summary.

Per policy step (20 ms) it rebuilds what the training env would have scored, with the training
reward kernels (`rl2_controller.rewards.reward_terms`), so "return" is on the thesis's scale.
Per friction segment: mean velocity-tracking error, falls, foot-slip distance, return, and the
recovery/identification times at each change of μ (`anymal_bringup.adaptation`).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from anymal_bringup import adaptation
from anymal_bringup.bag_data import BagData, value_at
from anymal_bringup.gait import gait_summary
from anymal_sim import constants, lockstep
from anymal_sim.message_layouts import CONTACT_FORCE, CONTACT_SLIP, CONTACT_THIGH
from rl2_controller import rewards as rew

ADAPT_THRESHOLD_M_S = 0.25
ADAPT_WINDOW_S = 0.5


@dataclass
class StepSeries:
    """Policy-rate series: index i is the step from tick t_i to tick t_i + 20 ms."""

    t_s: np.ndarray
    command: np.ndarray
    lin_vel_b: np.ndarray
    ang_vel_b: np.ndarray
    lin_err: np.ndarray
    reward: np.ndarray
    terms: dict[str, np.ndarray]


def policy_steps(data: BagData, weights: rew.RewardWeights | None = None) -> StepSeries:
    """Re-score the run step by step exactly like `LocomotionEnv.step` (thesis-scale reward)."""
    weights = weights or rew.RewardWeights()
    if data.state_ns.size == 0 or data.odom_ns.size == 0:
        raise ValueError("bag has no joint states or odometry")
    state_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.state_ns)}
    odom_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.odom_ns)}
    target_k = {int(lockstep.step_index(t)): i for i, t in enumerate(data.target_ns)}
    contacts_ok = data.contacts.shape[0] == data.state_ns.size
    reset_k = {int(lockstep.step_index(t)) for t, _ in data.resets}
    first = int(lockstep.step_index(int(data.state_ns[0])))
    first += (-first) % constants.DECIMATION
    last = int(lockstep.step_index(int(data.state_ns[-1])))
    feet = rew.FeetAirTime(1)
    dt = constants.POLICY_DT_S
    last_action = np.zeros((1, 12))
    rows: dict[str, list] = defaultdict(list)
    ticks = sorted(k for k in state_k if k >= first and (k - first) % constants.DECIMATION == 0)
    for k in ticks:  # the recorded ticks, never a range: one stray stamp cannot make it huge
        k1 = k + constants.DECIMATION
        if k1 > last or k1 not in state_k or k1 not in odom_k:
            continue
        t_ns = lockstep.step_stamp_ns(k)
        command = np.asarray(value_at(data.cmd, t_ns, np.zeros(3)))[None]
        if k in target_k:
            action = (
                data.targets[target_k[k]] - constants.DEFAULT_JOINT_POS_RAD
            ) / constants.ACTION_SCALE
        else:
            action = np.zeros(12)
        action = action[None]
        i0, i1, o1 = state_k[k], state_k[k1], odom_k[k1]
        v, w = data.lin_vel_b[o1][None], data.ang_vel_b[o1][None]
        joint_acc = ((data.qd[i1] - data.qd[i0]) / dt)[None]
        if contacts_ok:
            row = data.contacts[i1]
            in_contact = (row[CONTACT_FORCE] > constants.CONTACT_FORCE_THRESHOLD_N)[None]
            thighs = (row[CONTACT_THIGH] > 0.5)[None]
        else:
            in_contact = np.zeros((1, 4), dtype=bool)
            thighs = np.zeros((1, 4), dtype=bool)
        first_contact, last_air = feet.update(in_contact, dt)
        terms = rew.reward_terms(
            weights, command, v, w, data.tau[i1][None], joint_acc, action, last_action,
            first_contact, last_air, thighs, dt,
        )  # fmt: skip
        rows["t"].append(t_ns * 1e-9)
        rows["cmd"].append(command[0])
        rows["v"].append(v[0])
        rows["w"].append(w[0])
        rows["err"].append(float(np.linalg.norm(command[0, :2] - v[0, :2])))
        rows["reward"].append(float(sum(x[0] for x in terms.values())))
        for name, x in terms.items():
            rows[f"term/{name}"].append(float(x[0]))
        last_action = action
        if k1 in reset_k:  # a new episode starts at k1: fresh timers and no last action
            feet.reset(np.array([0]))
            last_action = np.zeros((1, 12))
    terms_out = {k[5:]: np.array(v) for k, v in rows.items() if k.startswith("term/")}
    return StepSeries(
        np.array(rows["t"]), np.array(rows["cmd"]).reshape(-1, 3),
        np.array(rows["v"]).reshape(-1, 3), np.array(rows["w"]).reshape(-1, 3),
        np.array(rows["err"]), np.array(rows["reward"]), terms_out,
    )  # fmt: skip


def centred_average(
    t_s: np.ndarray, err: np.ndarray, start_s: float, end_s: float, window_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, means, complete) of the centred `window_s` moving average inside a segment.

    The window is clipped at the segment start (only post-change samples count); `complete`
    marks windows that end inside the segment.
    """
    sel = (t_s >= start_s - 1e-9) & (t_s < end_s - 1e-9)
    ts, es = t_s[sel], err[sel]
    half = window_s / 2
    csum = np.concatenate([[0.0], np.cumsum(es)])
    lo = np.searchsorted(ts, np.maximum(ts - half, start_s) - 1e-9)
    hi = np.searchsorted(ts, ts + half - 1e-9)
    means = (csum[hi] - csum[lo]) / np.maximum(hi - lo, 1)
    return ts, means, ts + half <= end_s + 1e-9


def time_above_s(
    t_s: np.ndarray,
    err: np.ndarray,
    start_s: float,
    end_s: float,
    threshold: float,
    window_s: float,
) -> float:
    """How long the centred moving average is >= threshold inside the segment (s)."""
    _ts, means, complete = centred_average(t_s, err, start_s, end_s, window_s)
    return float(np.count_nonzero(complete & (means >= threshold)) * constants.POLICY_DT_S)


def summarize(
    data: BagData,
    threshold_m_s: float = ADAPT_THRESHOLD_M_S,
    window_s: float = ADAPT_WINDOW_S,
) -> dict[str, object]:
    """The slip-test summary: totals plus one row per friction segment."""
    steps = policy_steps(data)
    end_s = float(data.state_ns[-1]) * 1e-9
    changes = data.friction or [(0, float("nan"), float("nan"), float("nan"))]
    slip_t = data.state_ns * 1e-9
    slip = (
        data.contacts[:, CONTACT_SLIP].sum(axis=1) * constants.PHYSICS_DT_S
        if data.contacts.size
        else None
    )
    if slip is not None and slip.size != slip_t.size:
        slip = None
    falls = [t * 1e-9 for t, reason in data.resets if reason in ("fall", "diverged")]
    est_t = data.estimate_ns * 1e-9
    mu_hat = data.estimate.get("mu")
    events = {
        round(e.time_s, 6): e
        for e in adaptation.adaptation_events(
            [(t_ns * 1e-9, mu) for t_ns, _s, _d, mu in changes], steps.t_s, steps.lin_err,
            end_s, threshold_m_s, None if mu_hat is None else (est_t, mu_hat),
        )
    }  # fmt: skip
    segments = []
    for j, (t_ns, static, dynamic, mu) in enumerate(changes):
        start = t_ns * 1e-9
        stop = changes[j + 1][0] * 1e-9 if j + 1 < len(changes) else end_s
        if stop <= start:
            continue
        sel = (steps.t_s >= start - 1e-9) & (steps.t_s < stop - 1e-9)
        seg_return = float(steps.reward[sel].sum())
        duration = stop - start
        event = events.get(round(start, 6))
        est_sel = (est_t >= start - 1e-9) & (est_t < stop - 1e-9)
        segments.append(
            {
                "start_s": round(start, 3),
                "end_s": round(stop, 3),
                "static": static,
                "dynamic": dynamic,
                "mujoco_mu": mu,
                "mean_tracking_error_m_s": float(steps.lin_err[sel].mean()) if sel.any() else None,
                "falls": sum(1 for f in falls if start <= f < stop),
                "foot_slip_m": None
                if slip is None
                else float(slip[(slip_t >= start) & (slip_t < stop)].sum()),
                "return": seg_return,
                "return_per_20s": seg_return * constants.EPISODE_LENGTH_S / duration,
                "friction_change": event is not None,  # a change of μ: recovery is measured
                "recovery_time_s": None if event is None else event.recovery_time_s,
                "identification_time_s": None if event is None else event.identification_time_s,
                "mu_estimate_mean": float(mu_hat[est_sel].mean())
                if mu_hat is not None and est_sel.any()
                else None,
                "time_above_threshold_s": time_above_s(
                    steps.t_s, steps.lin_err, start, stop, threshold_m_s, window_s
                ),
            }
        )
    total_return = float(steps.reward.sum())
    gait = gait_summary(data, [(s["start_s"], s["end_s"]) for s in segments])
    return {
        "sim_s": end_s,
        "policy_steps": int(steps.t_s.size),
        "return": total_return,
        "return_per_20s": total_return
        * constants.EPISODE_LENGTH_S
        / max(steps.t_s.size * constants.POLICY_DT_S, 1e-9),
        "mean_tracking_error_m_s": float(steps.lin_err.mean()) if steps.lin_err.size else None,
        "falls": len(falls),
        "foot_slip_m": None if slip is None else float(slip.sum()),
        "final_base_pos_w": [float(v) for v in data.pos_w[-1]],
        "adaptation": {
            "threshold_m_s": threshold_m_s,
            "recovery_hold_s": adaptation.RECOVERY_HOLD_S,
            "mu_tolerance": adaptation.MU_TOLERANCE,
            "mu_hold_s": adaptation.MU_HOLD_S,
            "time_above_window_s": window_s,
            "friction_changes": len(events),
            "recovered": sum(e.recovery_time_s is not None for e in events.values()),
            "recovery_median_s": adaptation.median_or_none(
                [e.recovery_time_s for e in events.values()]
            ),
            "identification_median_s": None
            if mu_hat is None
            else adaptation.median_or_none([e.identification_time_s for e in events.values()]),
            "identified": None
            if mu_hat is None
            else sum(e.identification_time_s is not None for e in events.values()),
        },
        "segments": segments,
        "gait": gait,
        "recorded": dict(sorted(data.counts.items())),
        "skipped": dict(sorted(data.skipped.items())),
    }
