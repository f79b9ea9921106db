"""Thesis-style table: t-interval over seeds, bold best, '*' for equivalent, vs. PPO."""

import numpy as np

from training.evaluate import build_tables, ci95


def _res(algo, test, values):
    return [
        {"algo": algo, "train": "RR", "test": test, "return": np.array([v]),
         "lin_vel_error_m_s": np.array([0.1]), "fell": np.array([0.0])}
        for v in values
    ]  # fmt: skip


def test_ci95_uses_the_t_distribution():
    m, h = ci95(np.array([1.0, 2.0, 3.0]))
    assert m == 2.0 and abs(h - 4.302652729911275 * 1.0 / np.sqrt(3)) < 1e-9


def test_best_is_bold_equivalent_is_starred_and_vs_ppo_is_relative():
    results = (
        _res("ppo", "1.0", [10.0, 11.0, 12.0])
        + _res("ppo-rnn-concat", "1.0", [20.0, 21.0, 22.0])
        + _res("ppo-rnn-hidden", "1.0", [18.5, 21.0, 23.0])
    )
    md, rows = build_tables(results, "return")
    line = next(ln for ln in md.splitlines() if ln.startswith("| 1.0"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2].startswith("**21.00")  # Concat best
    assert cells[4].endswith("*")  # Hidden not significantly different
    assert not cells[1].endswith("*")  # PPO clearly worse
    assert cells[3] == "+91 %"
    assert abs(rows[0]["ppo-rnn-concat_vs_ppo_pct"] - 100 * (21 - 11) / 11) < 1e-9


def test_lower_is_better_for_tracking_error():
    results = _res("ppo", "RR", [1.0, 1.0]) + _res("ppo-rnn-concat", "RR", [1.0, 1.0])
    for r in results:
        r["lin_vel_error_m_s"] = np.array([0.5 if r["algo"] == "ppo" else 0.2])
    md, _ = build_tables(results, "lin_vel_error_m_s")
    assert "**0.20" in md
