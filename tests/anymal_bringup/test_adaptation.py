import numpy as np

from anymal_bringup.adaptation import adaptation_events, median_or_none, time_until_held_below

DT = 0.02


def _trace(duration_s: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, duration_s, DT)
    return t, np.full(t.size, 0.05)


def test_failure_right_after_a_change_is_not_recovered():
    t, err = _trace()
    err[t >= 5.0] = 0.6  # tracking fails from the change on and never comes back
    (event,) = adaptation_events([(0.0, 1.0), (5.0, 0.01)], t, err, 10.0, 0.25)
    assert event.recovery_time_s is None


def test_failure_that_starts_shortly_after_the_change_is_not_an_instant_adaptation():
    t, err = _trace()
    err[t >= 5.1] = 0.6  # still fine at the change itself, then lost
    (event,) = adaptation_events([(0.0, 1.0), (5.0, 0.01)], t, err, 10.0, 0.25)
    assert event.recovery_time_s is None


def test_recovery_after_0_7_s_scores_0_7_s():
    t, err = _trace()
    err[(t >= 5.0) & (t < 5.7 - 1e-9)] = 0.5
    (event,) = adaptation_events([(0.0, 1.0), (5.0, 0.1)], t, err, 10.0, 0.25)
    assert abs(event.recovery_time_s - 0.7) < 1e-9


def test_a_command_step_alone_is_no_adaptation_event():
    t, err = _trace()
    err[(t >= 3.0) & (t < 4.0)] = 0.8  # a command step: error spike, friction unchanged
    assert adaptation_events([(0.0, 1.0)], t, err, 10.0, 0.25) == []
    # a re-published schedule entry with the same μ is not a change either
    assert adaptation_events([(0.0, 1.0), (3.0, 1.0)], t, err, 10.0, 0.25) == []


def test_hold_must_fit_before_the_next_change():
    t, err = _trace()
    err[(t >= 5.0) & (t < 5.5)] = 0.5
    # fine from 5.5 s, but the next change comes at 6.2 s: only 0.7 s of good tracking
    events = adaptation_events([(0.0, 1.0), (5.0, 0.1), (6.2, 0.5)], t, err, 10.0, 0.25)
    assert events[0].recovery_time_s is None
    assert events[1].recovery_time_s == 0.0


def test_identification_time_uses_the_estimate():
    t, err = _trace()
    mu_hat = np.where(t < 5.3, 1.0, 0.12)  # the estimate reaches the new μ 0.3 s after the change
    (event,) = adaptation_events(
        [(0.0, 1.0), (5.0, 0.1)], t, err, 10.0, 0.25, mu_estimate=(t, mu_hat)
    )
    assert abs(event.identification_time_s - 0.3) < 1e-9
    assert event.recovery_time_s == 0.0


def test_time_until_held_below_and_median():
    t = np.arange(0.0, 3.0, DT)
    v = np.where(t < 1.0, 1.0, 0.0)
    assert abs(time_until_held_below(t, v, 0.0, 3.0, 0.5, 1.0) - 1.0) < 1e-9
    assert time_until_held_below(t, v, 0.0, 1.5, 0.5, 1.0) is None
    assert median_or_none([None, 1.0, 3.0]) == 2.0
    assert median_or_none([None]) is None
