"""Slip-test scenarios: duration, a /cmd_vel schedule and a friction condition (ROS-free).

A scenario is the whole input of a run. The ROS launcher plays it (TwistStamped commands valid
from their stamp, the terrain manager's friction schedule) and the sim-to-sim check feeds the
very same schedules to the training env, so the two runs see identical inputs.
YAML form (every key optional):

    duration_s: 30
    friction: RI          # 0.0 | 0.1 | 0.5 | 1.0 | RR | RI | path/to/friction_schedule.yaml
    seed: 0
    cmd_vel:              # [time_s, vx, vy, wz], piecewise constant
      - [0.0, 0.0, 0.0, 0.0]
      - [1.0, 0.6, 0.0, 0.0]
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from anymal_sim import constants, lockstep
from terrain_manager.friction import normalize_condition
from terrain_manager.timeline import FrictionChange, resolve_changes

# Stand for 1 s after the drop, walk, walk and turn, walk faster.
DEFAULT_CMD_VEL: tuple[tuple[float, float, float, float], ...] = (
    (0.0, 0.0, 0.0, 0.0),
    (1.0, 0.6, 0.0, 0.0),
    (10.0, 0.4, 0.0, 0.4),
    (20.0, 0.8, 0.0, 0.0),
)


@dataclass(frozen=True)
class Scenario:
    duration_s: float = 30.0
    friction: str = "RI"
    seed: int = 0
    cmd_vel: tuple[tuple[float, float, float, float], ...] = field(
        default_factory=lambda: DEFAULT_CMD_VEL
    )

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "duration_s", float(self.duration_s))
        except (TypeError, ValueError):
            raise ValueError(f"duration_s must be a number > 0, got {self.duration_s!r}") from None
        if not 0 < self.duration_s < np.inf:
            raise ValueError(f"duration_s must be a finite number > 0, got {self.duration_s}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        try:
            rows = [tuple(float(v) for v in row) for row in self.cmd_vel]
        except (TypeError, ValueError):
            rows = []
        if not rows or any(len(r) != 4 for r in rows):
            raise ValueError(
                f"cmd_vel must be a non-empty list of [time_s, vx, vy, wz], got {self.cmd_vel!r}"
            )
        times = [r[0] for r in rows]
        if times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"cmd_vel times must start at 0 and increase, got {times}")
        if not np.all(np.isfinite(rows)):
            raise ValueError("cmd_vel contains NaN or Inf")
        object.__setattr__(self, "cmd_vel", tuple(rows))
        friction = str(self.friction)
        is_file = friction.endswith((".yaml", ".yml")) or Path(friction).is_file()
        object.__setattr__(
            self, "friction", friction if is_file else normalize_condition(friction)
        )

    @staticmethod
    def from_yaml(path: str | Path) -> Scenario:
        """Read a scenario file; anything that is not a valid scenario is a one-line ValueError."""
        try:
            data = yaml.safe_load(Path(path).read_text()) or {}
        except OSError as exc:
            raise ValueError(f"{path}: cannot read the scenario: {exc.strerror or exc}") from exc
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: malformed YAML: {' '.join(str(exc).split())}") from exc
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a scenario is a mapping")
        unknown = set(data) - {"duration_s", "friction", "seed", "cmd_vel"}
        if unknown:
            raise ValueError(f"{path}: unknown scenario keys {sorted(unknown)}")
        if "cmd_vel" in data:
            rows = data["cmd_vel"]
            if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
                raise ValueError(f"{path}: cmd_vel must be a list of [time_s, vx, vy, wz]")
            data["cmd_vel"] = tuple(tuple(r) for r in rows)
        if "friction" in data:
            friction = str(data["friction"])
            relative = Path(path).parent / friction
            data["friction"] = str(relative) if relative.is_file() else friction
        try:
            return Scenario(**data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc

    def with_overrides(self, **changes: object) -> Scenario:
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    # ------------------------------------------------------------------ schedules
    def command_at_ns(self, t_ns: int) -> np.ndarray:
        """(vx, vy, wz) in force at sim time t_ns (same rule as the controller's queue)."""
        cmd = np.zeros(3)
        for t_s, vx, vy, wz in self.cmd_vel:
            if lockstep.seconds_to_ns(t_s) <= t_ns + lockstep.GRID_TOLERANCE_NS:
                cmd = np.array([vx, vy, wz])
        return cmd

    def friction_changes(self) -> list[FrictionChange]:
        return resolve_changes(self.friction, self.duration_s, constants.POLICY_DT_S, self.seed)

    @property
    def policy_steps(self) -> int:
        return round(self.duration_s / constants.POLICY_DT_S)
