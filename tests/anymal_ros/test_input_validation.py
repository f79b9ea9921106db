"""Input validation shared by the nodes: joint names, vectors, stamps, trouble episodes, resets."""

from __future__ import annotations

import numpy as np
import pytest

from anymal_ros.input_validation import (
    HELD,
    InputError,
    JointNameMap,
    ResetGate,
    StampGuard,
    TroubleTracker,
    check_vector,
    reset_frame_id,
    reset_reason,
)
from anymal_sim import constants, lockstep


def test_joint_name_map_reorders_by_name_and_refuses_unknown_missing_duplicate():
    m = JointNameMap(constants.JOINT_NAMES)
    assert m.permutation(list(constants.JOINT_NAMES)) is None
    names = list(reversed(constants.JOINT_NAMES))
    values = np.arange(12.0)[::-1].copy()  # value i belongs to JOINT_NAMES[i]
    perm = m.permutation(names)
    np.testing.assert_array_equal(m.reorder(values, perm), np.arange(12.0))
    for bad in (
        list(constants.JOINT_NAMES[:11]),
        [*constants.JOINT_NAMES[:11], "LF_XXX"],
        [*constants.JOINT_NAMES[:11], constants.JOINT_NAMES[0]],
    ):
        with pytest.raises(InputError) as err:
            m.permutation(bad)
        assert err.value.kind == "joint_names"


@pytest.mark.parametrize(
    ("values", "kind"),
    [
        (np.ones(11), "size"),
        (np.r_[np.ones(11), np.nan], "non_finite"),
        (np.r_[np.ones(11), np.inf], "non_finite"),
        (np.r_[np.ones(11), 1e9], "magnitude"),
    ],
)
def test_check_vector_rejects_bad_arrays(values, kind):
    with pytest.raises(InputError) as err:
        check_vector(values, 12, 100.0, "x")
    assert err.value.kind == kind
    np.testing.assert_array_equal(check_vector(np.ones(12), 12, 100.0, "x"), np.ones(12))


def test_stamp_guard_rejects_backwards_and_jumps_then_resyncs_on_a_new_timeline():
    g = StampGuard(resync_after=10, max_forward_ns=lockstep.seconds_to_ns(1.0))
    assert g.check(lockstep.seconds_to_ns(5.0)) is False
    for bad in (
        lockstep.seconds_to_ns(4.0),
        lockstep.seconds_to_ns(5.0),
        lockstep.seconds_to_ns(100.0),
    ):
        with pytest.raises(InputError):
            g.check(bad)
    assert g.check(lockstep.seconds_to_ns(5.005)) is False  # the stream goes on
    # A restarted sim: 0.000, 0.005, 0.010 ... accepted after 3 consistent messages.
    g = StampGuard(resync_after=3)
    g.check(lockstep.seconds_to_ns(5.0))
    with pytest.raises(InputError):
        g.check(0)
    with pytest.raises(InputError):
        g.check(5_000_000)
    assert g.check(10_000_000) is True
    assert g.check(15_000_000) is False
    with pytest.raises(InputError):
        g.check(-1)


def test_trouble_tracker_logs_once_per_episode_and_counts_every_message():
    warnings, infos = [], []
    t = TroubleTracker("joint states", warnings.append, infos.append, "zero torque")
    for _ in range(100):
        t.report("NaN in position", "non_finite")
    t.clear()
    t.clear()
    t.report("stale", "stale")
    assert len(warnings) == 2 and len(infos) == 1
    assert "zero torque" in warnings[0] and "100" in infos[0]
    s = t.stats()
    assert s["episodes"] == 2 and s["bad_messages"] == 101
    assert s["reasons"] == {"non_finite": 100, "stale": 1} and s["active"]
    flappy = TroubleTracker("torques", warnings.append, infos.append, "hold", clear_after=3)
    for _ in range(5):  # bad, good, bad, good ...: one episode, not five
        flappy.report("late", "stale")
        flappy.clear()
    assert flappy.episodes == 1 and flappy.active
    for _ in range(3):
        flappy.clear()
    assert not flappy.active


def test_reset_gate_accepts_only_the_sessions_events_once_each():
    gate = ResetGate()
    gate.set_session("abc")
    assert gate.check("fall", 100) is not None  # no token: a forged or foreign event
    assert gate.check(reset_frame_id("fall", "xyz"), 100) is not None
    assert gate.check(reset_frame_id("fall", "abc"), 100) is None
    assert gate.check(reset_frame_id("fall", "abc"), 100) is not None  # a replay
    assert gate.check(reset_frame_id("service", "abc"), 200) is None
    assert (gate.accepted, gate.refused) == (2, 3)


def test_reset_gate_judges_events_that_arrive_before_the_session_when_it_comes():
    """Latched topics have no order between them: the sim's first reset may beat its token."""
    gate = ResetGate()
    assert gate.check("fall", 50) == HELD  # a forged one
    assert gate.check(reset_frame_id("service", "abc"), 100) == HELD  # the sim's own
    assert (gate.accepted, gate.refused) == (0, 0)
    judged = gate.set_session("abc")
    assert [reason is None for _, reason in judged] == [False, True]
    assert judged[1][0] == reset_frame_id("service", "abc")
    assert (gate.accepted, gate.refused) == (1, 1)
    assert gate.set_session("abc") == []  # judged once
    assert gate.check(reset_frame_id("service", "abc"), 100) is not None  # now a replay
    assert reset_reason(reset_frame_id("service", "abc")) == "service"
    assert reset_reason("fall") == "fall"
