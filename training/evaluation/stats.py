"""The statistics of the tables: 95 % t-intervals and Welch's test against the best."""

from __future__ import annotations

import numpy as np
from scipy import stats

ALPHA = 0.05  # significance level of "not significantly different from the best"


def t95_half_width(std: np.ndarray | float, n: int) -> np.ndarray | float:
    """Half-width of the 95 % t-interval of a mean of `n` values with sample std `std`."""
    return stats.t.ppf(0.975, n - 1) * std / np.sqrt(n)


def ci95(values: np.ndarray) -> tuple[float, float]:
    """(mean, half-width of the 95 % t-interval); half-width nan for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(t95_half_width(v.std(ddof=1), v.size))


def welch_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided p of Welch's t-test; 1 for spread-free equal values, 0 for spread-free
    different ones, nan with fewer than 2 values on a side.
    """
    if a.size < 2 or b.size < 2:
        return float("nan")
    if np.ptp(a) == 0 and np.ptp(b) == 0:  # no spread: the t-test is undefined (p = nan)
        return 1.0 if a[0] == b[0] else 0.0
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def equivalent(a: np.ndarray, b: np.ndarray) -> bool:
    """Not significantly different (Welch's two-sided t-test at ALPHA); spread-free equal
    values count as equivalent.
    """
    p = welch_p(a, b)
    return bool(p >= ALPHA)  # nan (too few values) compares False
