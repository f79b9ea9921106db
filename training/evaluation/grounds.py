"""The test conditions: the six friction conditions, the rough terrains and constant-μ grounds.

A test condition is applied to the env config a run was trained with (`condition_env_config`);
`condition_sort_key` is the order of the tables' rows.
"""

from __future__ import annotations

import argparse
from typing import Any

from terrain_manager.friction import FrictionSchedule, ScheduleEntry
from training.rl.config import ConfigError, from_dict
from training.task.conditions import FRICTIONS, TERRAINS, TEST_TERRAINS
from training.task.env_config import EnvConfig

# Table 4.8's rows: the rough test terrains.
CONDITIONS = (*FRICTIONS, *TEST_TERRAINS)
MU_PREFIX = "mu"  # "mu0.06": a constant-friction test ground
# Env keys that only shape the reward: evaluation drops a run's values for the defaults, which
# are the thesis's reward (a fine-tune's extra terms would otherwise change the return's scale).
THESIS_REWARD_KEYS = ("reward_weights", "base_height_target_m")


def mu_condition(mu: float) -> str:
    """The test-condition name of a constant-μ ground."""
    return f"{MU_PREFIX}{mu:g}"


def constant_mu(condition: str) -> float | None:
    """μ of a "mu<value>" test condition, e.g. "mu0.06"; None for any other condition name.

    One MuJoCo coefficient (static = dynamic) for the whole episode: the grounds between the
    thesis's FI values that `friction_sweep.py` probes. "mu0.1" is the same ground as FI 0.1.
    """
    if not condition.startswith(MU_PREFIX):
        return None
    try:
        mu = float(condition[len(MU_PREFIX) :])
    except ValueError:
        mu = float("nan")
    if not 0.0 <= mu <= 10.0:
        raise ConfigError(f"friction condition {condition!r}: expected mu<0..10>, e.g. mu0.06")
    return mu


def condition_env_config(train_env: dict[str, Any], condition: str) -> EnvConfig:
    """The run's env config with one test condition applied.

    A friction condition (or "mu<value>") keeps the run's ground; a terrain condition keeps the
    run's friction and spreads the robots evenly over all difficulty levels of that terrain,
    without curriculum. Every run is evaluated on the CPU path (C MuJoCo, numpy), wherever it
    was trained, so that all tables share one simulator and a GPU-trained run needs no GPU.
    Every run is also scored with the thesis's reward (Table 3.2 weights, unclipped), whatever
    reward it was trained with, so that returns compare across experiments and with the thesis.
    """
    env = {k: v for k, v in train_env.items() if k not in THESIS_REWARD_KEYS}
    env["only_positive_rewards"] = False
    env.update(backend="mujoco", device="cpu", arrays="numpy")
    mu = constant_mu(condition)
    if condition in FRICTIONS:
        env["friction"] = condition
    elif mu is not None:
        env["friction"] = FrictionSchedule((ScheduleEntry(0.0, mu, mu),))
    elif condition in TERRAINS and condition != "flat":
        terrain = dict(env.get("terrain") or {})
        levels = int(terrain.get("num_levels", 5))
        terrain.update(kind=condition, curriculum=False, max_init_level=levels - 1)
        env["terrain"] = terrain
    else:
        raise ConfigError(
            f"unknown test condition {condition!r}; expected one of {CONDITIONS} or mu<value>"
        )
    return from_dict(EnvConfig, env)


def condition_arg(text: str) -> str:
    """The `--conditions` type: a name of CONDITIONS or mu<value>."""
    if text in CONDITIONS:
        return text
    try:
        if constant_mu(text) is not None:
            return text
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc
    raise argparse.ArgumentTypeError(f"{text!r}: expected one of {CONDITIONS} or mu<value>")


def condition_sort_key(c: str) -> tuple[int, float, str]:
    """Table order: the thesis's conditions first, then mu<value> grounds by μ."""
    if c in CONDITIONS:
        return (CONDITIONS.index(c), 0.0, c)
    try:
        return (len(CONDITIONS), constant_mu(c) or 0.0, c)  # mu conditions by value
    except ValueError:
        return (len(CONDITIONS), 0.0, c)
