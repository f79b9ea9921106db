"""The terrain node's start-up check: schedules the sim cannot apply change by change."""

from __future__ import annotations

import pytest

from anymal_ros.params import StartupError
from terrain_manager.node import check_deliverable
from terrain_manager.timeline import FrictionChange


def test_schedules_the_sim_cannot_apply_change_by_change_are_refused():
    every_20ms = [FrictionChange(i * 0.02, 0.5, 0.5) for i in range(150)]
    check_deliverable(every_20ms, window_s=2.02, depth=1000)  # fine
    with pytest.raises(StartupError, match="same 20 ms policy boundary"):
        check_deliverable([FrictionChange(i * 0.01, 0.5, 0.5) for i in range(5)], 2.0, 1000)
    with pytest.raises(StartupError, match="more than history_depth = 10"):
        check_deliverable(every_20ms, window_s=2.02, depth=10)
