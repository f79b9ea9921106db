"""Friction conditions of the thesis (FI 0.0/0.1/0.5/1.0, RR, RI) and user schedules.

The thesis gives each condition as a (static, dynamic) pair of Coulomb coefficients. MuJoCo has a
single coefficient per contact, so a pair is realised as `mujoco_coefficient(static, dynamic)` =
min(static, dynamic): a loaded foot that starts to slip keeps sliding at the lower of the two, and
for the fixed conditions (static == dynamic) the mapping is exact. docs/DECISIONS.md explains why.

Everything here is vectorized over environments so that training (N envs) and the terrain
manager node (N = 1) run the same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

FIXED_CONDITIONS: dict[str, float] = {"0.0": 0.0, "0.1": 0.1, "0.5": 0.5, "1.0": 1.0}
RANDOM_CONDITIONS: tuple[str, ...] = ("RR", "RI")
CONDITIONS: tuple[str, ...] = (*FIXED_CONDITIONS, *RANDOM_CONDITIONS)

# Range of the independently drawn static and dynamic coefficients in RR and RI.
DEFAULT_RANDOM_RANGE: tuple[float, float] = (0.0, 1.0)
# RI redraws the pair every U(5, 10) s of simulated time.
DEFAULT_RI_INTERVAL_S: tuple[float, float] = (5.0, 10.0)


def mujoco_coefficient(static: np.ndarray | float, dynamic: np.ndarray | float) -> np.ndarray:
    """MuJoCo's single Coulomb coefficient for a (static, dynamic) pair: the smaller one."""
    return np.minimum(np.asarray(static, dtype=np.float64), np.asarray(dynamic, dtype=np.float64))


def normalize_condition(name: str | float) -> str:
    """Accept '0.1', 0.1, 'FI0.1', 'fi 0.1', 'rr', 'RI' and return the canonical name."""
    value = None
    if isinstance(name, (int, float)) and not isinstance(name, bool):
        value = float(name)
        text = f"{value:.1f}"
    elif isinstance(name, str):
        text = name.strip().upper().replace("FI", "").replace("_", "").strip()
        if text not in RANDOM_CONDITIONS:
            try:
                value = float(text)
                text = f"{value:.1f}"
            except ValueError:
                text = name
    else:
        raise ValueError(f"friction condition must be a name or a number, got {name!r}")
    if text not in CONDITIONS or (value is not None and value != FIXED_CONDITIONS[text]):
        raise ValueError(
            f"unknown friction condition {name!r}; expected one of {list(CONDITIONS)}"
        )
    return text


@dataclass(frozen=True)
class ScheduleEntry:
    time_s: float
    static: float
    dynamic: float


@dataclass(frozen=True)
class FrictionSchedule:
    """Piecewise-constant (static, dynamic) friction over time since the episode (or run) start."""

    entries: tuple[ScheduleEntry, ...]

    def __post_init__(self) -> None:
        if not self.entries:
            raise ValueError("a friction schedule needs at least one entry")
        times = [e.time_s for e in self.entries]
        if times[0] != 0.0:
            raise ValueError(f"a friction schedule must start at time_s 0, got {times[0]}")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"schedule times must be strictly increasing, got {times}")
        for e in self.entries:
            for label, v in (("static", e.static), ("dynamic", e.dynamic)):
                if not np.isfinite(v) or v < 0 or v > 10:
                    raise ValueError(
                        f"schedule {label} friction at t={e.time_s} s must be in [0, 10], got {v}"
                    )

    def at(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(static, dynamic) arrays at times `t_s` (s)."""
        times = np.array([e.time_s for e in self.entries])
        idx = np.clip(np.searchsorted(times, np.asarray(t_s), side="right") - 1, 0, None)
        static = np.array([e.static for e in self.entries])[idx]
        dynamic = np.array([e.dynamic for e in self.entries])[idx]
        return static, dynamic

    @staticmethod
    def from_dict(data: object) -> FrictionSchedule:
        """Parse a mapping with a 'schedule' list.

        Each entry has time_s and either fi or both static and dynamic, e.g.
        `{"schedule": [{"time_s": 0, "fi": 1.0}, {"time_s": 9, "static": 0.5, "dynamic": 0.3}]}`.
        """
        if not isinstance(data, dict) or "schedule" not in data:
            raise ValueError("friction schedule YAML must be a mapping with a 'schedule' list")
        unknown = set(data) - {"schedule", "description"}
        if unknown:
            raise ValueError(f"unknown keys in friction schedule: {sorted(unknown)}")
        rows = data["schedule"]
        if not isinstance(rows, list) or not rows:
            raise ValueError("'schedule' must be a non-empty list of entries")
        entries = []
        for i, row in enumerate(rows):
            if not isinstance(row, dict):
                raise ValueError(f"schedule entry {i} must be a mapping, got {row!r}")
            extra = set(row) - {"time_s", "fi", "static", "dynamic"}
            if extra:
                raise ValueError(f"schedule entry {i}: unknown keys {sorted(extra)}")
            if "time_s" not in row:
                raise ValueError(f"schedule entry {i} has no time_s")
            try:
                t = float(row["time_s"])
                if "fi" in row:
                    if "static" in row or "dynamic" in row:
                        raise ValueError(f"schedule entry {i}: give either fi or static/dynamic")
                    static = dynamic = float(row["fi"])
                elif "static" in row and "dynamic" in row:
                    static, dynamic = float(row["static"]), float(row["dynamic"])
                else:
                    raise ValueError(f"schedule entry {i} needs fi, or both static and dynamic")
            except (TypeError, ValueError) as exc:
                raise ValueError(f"schedule entry {i}: {exc}") from exc
            if not np.isfinite(t):
                raise ValueError(f"schedule entry {i}: time_s must be finite")
            entries.append(ScheduleEntry(t, static, dynamic))
        return FrictionSchedule(tuple(entries))

    @staticmethod
    def from_yaml(path: str | Path) -> FrictionSchedule:
        try:
            data = yaml.safe_load(Path(path).read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"malformed friction schedule YAML {path}: {exc}") from exc
        except OSError as exc:
            raise ValueError(f"cannot read friction schedule {path}: {exc}") from exc
        return FrictionSchedule.from_dict(data)


class FrictionSampler:
    """Per-environment friction under one condition, advanced in simulated time.

    Args:
        condition: a name from CONDITIONS, or a FrictionSchedule.
        num_envs: number of environments.
        rng: random generator (RR/RI draws, RI intervals).
        random_range: range of the static and dynamic draws of RR and RI.
        ri_interval_s: range of the RI redraw interval.

    """

    def __init__(
        self,
        condition: str | float | FrictionSchedule,
        num_envs: int,
        rng: np.random.Generator,
        random_range: tuple[float, float] = DEFAULT_RANDOM_RANGE,
        ri_interval_s: tuple[float, float] = DEFAULT_RI_INTERVAL_S,
    ) -> None:
        lo, hi = random_range
        if not (0 <= lo <= hi) or not np.isfinite(hi):
            raise ValueError(f"random_range must satisfy 0 <= lo <= hi, got {random_range}")
        if not (0 < ri_interval_s[0] <= ri_interval_s[1]):
            raise ValueError(f"ri_interval_s must satisfy 0 < lo <= hi, got {ri_interval_s}")
        self.schedule = condition if isinstance(condition, FrictionSchedule) else None
        self.condition = "schedule" if self.schedule else normalize_condition(condition)
        self.num_envs = num_envs
        self.rng = rng
        self.random_range = (float(lo), float(hi))
        self.ri_interval_s = ri_interval_s
        self.static = np.ones(num_envs)
        self.dynamic = np.ones(num_envs)
        self.elapsed_s = np.zeros(num_envs)
        self.next_change_s = np.full(num_envs, np.inf)
        self.reset(np.arange(num_envs))

    @property
    def coefficient(self) -> np.ndarray:
        """(N,) the MuJoCo ground coefficient to apply."""
        return mujoco_coefficient(self.static, self.dynamic)

    def _draw(self, ids: np.ndarray) -> None:
        lo, hi = self.random_range
        self.static[ids] = self.rng.uniform(lo, hi, ids.size)
        self.dynamic[ids] = self.rng.uniform(lo, hi, ids.size)

    def reset(self, env_ids: np.ndarray) -> None:
        """Start a new episode in `env_ids`: RR and RI redraw, schedules restart at t = 0."""
        ids = np.asarray(env_ids, dtype=np.int64)
        self.elapsed_s[ids] = 0.0
        if self.schedule is not None:
            self.static[ids], self.dynamic[ids] = self.schedule.at(np.zeros(ids.size))
        elif self.condition in FIXED_CONDITIONS:
            self.static[ids] = self.dynamic[ids] = FIXED_CONDITIONS[self.condition]
        else:
            self._draw(ids)
            if self.condition == "RI":
                self.next_change_s[ids] = self.rng.uniform(*self.ri_interval_s, ids.size)

    def step(self, dt_s: float) -> np.ndarray:
        """Advance time by `dt_s`; return the env ids whose friction changed."""
        self.elapsed_s += dt_s
        if self.schedule is not None:
            before = self.coefficient
            self.static[:], self.dynamic[:] = self.schedule.at(self.elapsed_s)
            return np.nonzero(self.coefficient != before)[0]
        if self.condition != "RI":
            return np.empty(0, dtype=np.int64)
        due = np.nonzero(self.elapsed_s >= self.next_change_s)[0]
        if due.size:
            self._draw(due)
            self.next_change_s[due] = self.elapsed_s[due] + self.rng.uniform(
                *self.ri_interval_s, due.size
            )
        return due
