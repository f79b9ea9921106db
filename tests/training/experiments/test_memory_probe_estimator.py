import numpy as np

from training.experiments.memory_probe import identification_times_s, probe


def _data(estimate_lag_samples: int) -> dict:
    """2 robots x 100 samples (0.04 s each); μ changes 1.0 -> 0.2 at sample 40."""
    mu = np.where(np.arange(100) < 40, 1.0, 0.2)
    since = np.concatenate([np.arange(40), np.arange(60)]) * 0.04
    est = np.where(np.arange(100) < 40 + estimate_lag_samples, 1.0, 0.25)
    two = lambda x: np.stack([x, x])  # noqa: E731
    rng = np.random.default_rng(0)
    return {
        "policy": "p", "algo": "ppo", "seed": 0, "train_friction": "RR", "recurrent": False,
        "sample_dt_s": 0.04, "mu": two(mu), "since_change_s": two(since), "estimate": two(est),
        "obs": rng.normal(size=(2, 100, 3)), "history": rng.normal(size=(2, 100, 6)),
    }  # fmt: skip


def test_identification_time_counts_from_the_change_until_the_estimate_holds():
    times = identification_times_s(_data(estimate_lag_samples=5))
    assert len(times) == 2 and all(abs(t - 0.2) < 1e-9 for t in times)


def test_estimator_is_scored_directly_and_reported():
    out = probe(_data(estimate_lag_samples=0), mlp_iterations=10)
    assert out["probes"]["estimator/direct"]["r2"] > 0.9
    assert out["identification"] == {"changes": 2, "identified": 2, "median_s": 0.0}
