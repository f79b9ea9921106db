"""A friction condition resolved into a list of timed changes (ROS-free).

The terrain manager node publishes these; the slip test and the sim-to-sim check build the
training env's schedule from the same list, so both paths change friction at the same step.
RI is resolved by stepping the training `FrictionSampler` itself at the policy rate, so its
redraw times and values are exactly the ones a training episode with this seed would see.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from terrain_manager.friction import (
    DEFAULT_RANDOM_RANGE,
    DEFAULT_RI_INTERVAL_S,
    FrictionSampler,
    FrictionSchedule,
    ScheduleEntry,
    mujoco_coefficient,
)


@dataclass(frozen=True)
class FrictionChange:
    time_s: float  # sim time from which the pair is in force
    static: float
    dynamic: float

    @property
    def mujoco_mu(self) -> float:
        return float(mujoco_coefficient(self.static, self.dynamic))


def resolve_changes(
    condition: str,
    duration_s: float,
    step_s: float,
    seed: int = 0,
    random_range: tuple[float, float] = DEFAULT_RANDOM_RANGE,
    ri_interval_s: tuple[float, float] = DEFAULT_RI_INTERVAL_S,
) -> list[FrictionChange]:
    """Changes over [0, duration_s] for an FI name, RR, RI or a schedule YAML path.

    Args:
        condition: "0.0", "FI 0.5", "RR", "RI", ... or the path of a friction schedule YAML.
        duration_s: how far ahead to resolve time-varying conditions.
        step_s: the step at which the training env advances friction (the policy step).
        seed: RR/RI draws.
        random_range: RR/RI coefficient range.
        ri_interval_s: RI redraw interval range.

    """
    if condition.endswith((".yaml", ".yml")) or Path(condition).is_file():
        schedule = FrictionSchedule.from_yaml(condition)
        return [FrictionChange(e.time_s, e.static, e.dynamic) for e in schedule.entries]
    rng = np.random.default_rng(seed)
    sampler = FrictionSampler(condition, 1, rng, random_range, ri_interval_s)
    changes = [FrictionChange(0.0, float(sampler.static[0]), float(sampler.dynamic[0]))]
    if sampler.condition != "RI":
        return changes
    for i in range(1, int(round(duration_s / step_s)) + 1):
        if sampler.step(step_s).size:
            changes.append(
                FrictionChange(i * step_s, float(sampler.static[0]), float(sampler.dynamic[0]))
            )
    return changes


def to_schedule(changes: list[FrictionChange], shift_s: float = 0.0) -> FrictionSchedule:
    """A FrictionSchedule (for the training env); later entries moved by `shift_s`.

    The env compares an accumulated float time with each entry, so a change exactly on the
    policy grid may land one step late; shifting by minus half a step removes the ambiguity.
    """
    entries = [
        ScheduleEntry(c.time_s + (shift_s if i else 0.0), c.static, c.dynamic)
        for i, c in enumerate(changes)
    ]
    return FrictionSchedule(tuple(entries))
