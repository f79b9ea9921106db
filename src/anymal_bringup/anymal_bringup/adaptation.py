"""How fast a policy adapts to a friction change, measured honestly (ROS-free).

An adaptation event is a change of the ground's μ, nothing else: a command step inside a
friction segment is not one. For each event:

- recovery time: from the change until the tracking error stays below `threshold` for at least
  `hold_s` (1 s). A policy that keeps tracking through the change scores 0; one that starts to
  fail right after it and never recovers scores None ("not recovered"), not 0.
- identification time (policies with a ground estimator): from the change until |μ̂ − μ| stays
  below `mu_tolerance` (0.1) for at least `mu_hold_s` (0.5 s).

Both use the per-policy-step samples as they are (no smoothing), so a synthetic trace with a
step at 0.7 s scores 0.7 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RECOVERY_HOLD_S = 1.0
MU_TOLERANCE = 0.1
MU_HOLD_S = 0.5
MIN_MU_CHANGE = 1e-6  # a "change" to the same μ (a re-published schedule entry) is no event


def time_until_held_below(
    t_s: np.ndarray, value: np.ndarray, start_s: float, end_s: float, limit: float, hold_s: float
) -> float | None:
    """Seconds from `start_s` until `value` < `limit` holds for >= `hold_s` before `end_s`.

    Samples are per-step values at times `t_s` (sorted). The hold must fit inside
    [start_s, end_s): a segment that ends before the hold is complete scores None.
    """
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(value, dtype=np.float64)
    sel = (t >= start_s - 1e-9) & (t < end_s - 1e-9)
    t, good = t[sel], v[sel] < limit
    if t.size == 0:
        return None
    # Start of each run of consecutive good samples and the time the run ends (next bad sample
    # or the segment's end).
    bad_after = np.append(np.nonzero(~good)[0], t.size)
    i = 0
    while i < t.size:
        if not good[i]:
            i += 1
            continue
        j = bad_after[np.searchsorted(bad_after, i)]
        run_end = end_s if j == t.size else t[j]
        if run_end - t[i] >= hold_s - 1e-9:
            return max(0.0, float(t[i] - start_s))
        i = j
    return None


@dataclass(frozen=True)
class AdaptationEvent:
    time_s: float
    mu_before: float
    mu_after: float
    recovery_time_s: float | None
    identification_time_s: float | None = None  # None: not identified, or no estimator

    def as_dict(self) -> dict[str, float | None]:
        return {
            "time_s": round(self.time_s, 3),
            "mu_before": self.mu_before,
            "mu_after": self.mu_after,
            "recovery_time_s": self.recovery_time_s,
            "identification_time_s": self.identification_time_s,
        }


def adaptation_events(
    changes: list[tuple[float, float]],
    t_s: np.ndarray,
    tracking_error_m_s: np.ndarray,
    end_s: float,
    threshold_m_s: float,
    mu_estimate: tuple[np.ndarray, np.ndarray] | None = None,
    hold_s: float = RECOVERY_HOLD_S,
    mu_tolerance: float = MU_TOLERANCE,
    mu_hold_s: float = MU_HOLD_S,
) -> list[AdaptationEvent]:
    """One event per change of μ in `changes` [(time_s, μ), ...] (the first entry is the start).

    `mu_estimate` is (times_s, μ̂) of the policy's ground estimate, if it has one; each event is
    measured until the next change (or `end_s`).
    """
    events = []
    for k in range(1, len(changes)):
        (t0, mu), (_, mu_prev) = changes[k], changes[k - 1]
        if abs(mu - mu_prev) <= MIN_MU_CHANGE:
            continue
        stop = changes[k + 1][0] if k + 1 < len(changes) else end_s
        recovery = time_until_held_below(t_s, tracking_error_m_s, t0, stop, threshold_m_s, hold_s)
        ident = None
        if mu_estimate is not None:
            est_t, est_mu = (np.asarray(x, dtype=np.float64) for x in mu_estimate)
            ident = time_until_held_below(
                est_t, np.abs(est_mu - mu), t0, stop, mu_tolerance, mu_hold_s
            )
        events.append(AdaptationEvent(t0, mu_prev, mu, recovery, ident))
    return events


def median_or_none(values: list[float | None]) -> float | None:
    """Median of the recovered events (None if none recovered)."""
    done = [v for v in values if v is not None]
    return float(np.median(done)) if done else None
