"""The slip-test summary as text: one fixed-width line per friction segment, then totals."""

from __future__ import annotations

from anymal_bringup.gait import format_gait


def format_summary(summary: dict[str, object]) -> str:
    """A fixed-width table, one line per friction segment."""
    estimator = summary["adaptation"].get("identified") is not None
    head = (
        f"{'segment [s]':>15} {'mu_s':>5} {'mu_d':>5} {'mu':>5} {'err m/s':>8} {'falls':>5} "
        f"{'slip m':>7} {'return':>7} {'/20s':>6} {'recov s':>8} {'>thr s':>6}"
        + (f" {'mu_hat':>6} {'ident s':>8}" if estimator else "")
    )
    lines = [head, "-" * len(head)]

    def event_time(s: dict, key: str) -> str:
        value = s[key]
        return "-" if not s["friction_change"] else "never" if value is None else f"{value:.2f}"

    def estimate_columns(s: dict) -> str:
        mu_hat = s["mu_estimate_mean"]
        mu_txt = f"{mu_hat:6.2f}" if mu_hat is not None else f"{'-':>6}"
        return f" {mu_txt} {event_time(s, 'identification_time_s'):>8}"

    for s in summary["segments"]:
        err = s["mean_tracking_error_m_s"]
        slip = s["foot_slip_m"]
        lines.append(
            f"{s['start_s']:6.2f}-{s['end_s']:6.2f}  {s['static']:5.2f} {s['dynamic']:5.2f} "
            f"{s['mujoco_mu']:5.2f} {err if err is not None else float('nan'):8.3f} "
            f"{s['falls']:5d} {slip if slip is not None else float('nan'):7.2f} "
            f"{s['return']:7.2f} {s['return_per_20s']:6.2f} "
            f"{event_time(s, 'recovery_time_s'):>8} {s['time_above_threshold_s']:6.2f}"
            + (estimate_columns(s) if estimator else "")
        )
    lines.append(
        f"total {summary['sim_s']:.1f} s: return {summary['return']:.2f} "
        f"({summary['return_per_20s']:.2f} per 20 s, thesis scale), tracking error "
        f"{summary['mean_tracking_error_m_s']:.3f} m/s, {summary['falls']} falls, "
        f"foot slip {summary['foot_slip_m'] or 0:.2f} m"
    )
    a = summary["adaptation"]
    if a["friction_changes"]:

        def median(v: float | None) -> str:
            return "-" if v is None else f"{v:.2f} s"

        line = (
            f"friction changes {a['friction_changes']}: recovered {a['recovered']} (median "
            f"{median(a['recovery_median_s'])}; error < {a['threshold_m_s']} m/s held "
            f"{a['recovery_hold_s']:g} s)"
        )
        if a["identified"] is not None:
            line += (
                f", identified {a['identified']} (median {median(a['identification_median_s'])}"
                f"; |mu_hat - mu| < {a['mu_tolerance']} held {a['mu_hold_s']:g} s)"
            )
        lines.append(line)
    if summary.get("gait"):
        lines += ["", format_gait(summary["gait"], summary["segments"])]
    return "\n".join(lines)
