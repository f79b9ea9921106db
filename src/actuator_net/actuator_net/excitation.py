"""Joint-target excitation families for actuator data, each a pure function of a generator.

Every family returns targets of shape (num_steps, num_envs, 12) in rad at PHYSICS_DT_S and
names the rig it runs on. Training sees air_chirp, air_steps, ground_stance and
ground_pushoff; the test split adds two kinds of motion never seen in training: an open-loop
trot on the ground and an in-air multisine with a constant-velocity amplitude profile.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from anymal_sim import constants

# Inside the URDF HAA range of every leg (LF/LH -0.72..0.49, RF/RH -0.49..0.72 rad).
HAA_TARGET_LIMIT_RAD: float = 0.45
_KIND = np.array([constants.JOINT_KINDS.index(n[3:]) for n in constants.JOINT_NAMES])
IS_HAA = _KIND == constants.JOINT_KINDS.index("HAA")
IS_HFE = _KIND == constants.JOINT_KINDS.index("HFE")
# Direction that bends a leg (crouch): HFE and KFE towards their default sign, knee twice as far.
FLEX_DIRECTION = np.sign(constants.DEFAULT_JOINT_POS_RAD) * np.array([0.0, 1.0, 2.0])[_KIND]
_LEGS = np.arange(constants.NUM_JOINTS) // len(constants.JOINT_KINDS)
# Leg groups that push off together: all, front, hind, left, right, and the two diagonals.
_LEG_GROUPS = ((0, 1, 2, 3), (0, 1), (2, 3), (0, 2), (1, 3), (0, 3), (1, 2))

Generator = Callable[[np.random.Generator, int, int], np.ndarray]


@dataclass(frozen=True)
class Family:
    rig: str  # "air" (fixed base) or "ground" (free base)
    make_targets: Generator
    in_training: bool


def _finish(offsets_rad: np.ndarray) -> np.ndarray:
    """Default pose + offsets, HAA kept inside its range."""
    targets = constants.DEFAULT_JOINT_POS_RAD + offsets_rad
    targets[..., IS_HAA] = np.clip(
        targets[..., IS_HAA], -HAA_TARGET_LIMIT_RAD, HAA_TARGET_LIMIT_RAD
    )
    return targets


def _time(num_steps: int) -> np.ndarray:
    return np.arange(num_steps)[:, None, None] * constants.PHYSICS_DT_S


def air_chirp(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Log chirps 0.1 Hz -> f_end (2..10 Hz), amplitude capped by a random peak joint speed."""
    shape = (1, num_envs, constants.NUM_JOINTS)
    t, duration = _time(num_steps), num_steps * constants.PHYSICS_DT_S
    f0, f1 = 0.1, rng.uniform(2.0, 10.0, shape)
    growth = np.log(f1 / f0)
    freq = f0 * np.exp(growth * t / duration)
    phase = 2 * np.pi * f0 * duration / growth * (np.exp(growth * t / duration) - 1.0)
    amp = np.minimum(
        rng.uniform(0.05, 0.5, shape), rng.uniform(1.0, 10.0, shape) / (2 * np.pi * freq)
    )
    offset = rng.uniform(-0.2, 0.2, shape)
    return _finish(offset + amp * np.sin(phase + rng.uniform(0, 2 * np.pi, shape)))


def _random_holds(
    rng: np.random.Generator, shape: tuple[int, int, int], mean_hold_s: np.ndarray, amp: np.ndarray
) -> np.ndarray:
    """Piecewise-constant U(-amp, amp) levels that switch with mean hold time `mean_hold_s`."""
    switch = rng.random(shape) < constants.PHYSICS_DT_S / mean_hold_s
    switch[0] = True
    levels = rng.uniform(-1.0, 1.0, shape) * amp
    t_idx = np.arange(shape[0])[:, None, None]
    last = np.maximum.accumulate(np.where(switch, t_idx, 0), axis=0)
    return np.take_along_axis(levels, last, axis=0)


def air_steps(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Random target steps (mean hold 0.05-0.5 s), up to +-1.2 rad from default: saturating."""
    shape = (num_steps, num_envs, constants.NUM_JOINTS)
    mean_hold = rng.uniform(0.05, 0.5, (1, num_envs, constants.NUM_JOINTS))
    amp = rng.uniform(0.1, 1.2, (1, num_envs, 1))
    return _finish(_random_holds(rng, shape, mean_hold, amp))


def _sines(
    rng: np.random.Generator, num_envs: int, num_steps: int, n: int, f_range_hz: tuple
) -> tuple[np.ndarray, np.ndarray]:
    """N sines per joint: (unit-amplitude sum terms (T, N, 12, n), their frequencies)."""
    shape = (1, num_envs, constants.NUM_JOINTS, n)
    freq = np.exp(rng.uniform(np.log(f_range_hz[0]), np.log(f_range_hz[1]), shape))
    phase = rng.uniform(0, 2 * np.pi, shape)
    return np.sin(2 * np.pi * freq * _time(num_steps)[..., None] + phase), freq


def ground_stance(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Standing with smooth random posture changes (0.2-3 Hz) and small target steps."""
    waves, _ = _sines(rng, num_envs, num_steps, 4, (0.2, 3.0))
    amp = rng.uniform(0.05, 0.25, (1, num_envs, 1))
    shape = (num_steps, num_envs, constants.NUM_JOINTS)
    steps = _random_holds(rng, shape, np.full((1, num_envs, 1), 0.5), 0.5 * amp)
    return _finish(amp * waves.mean(axis=-1) * 2.0 + steps)


def ground_pushoff(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Repeated slow crouch -> fast extension (a push-off or hop) of a random group of legs."""
    dt = constants.PHYSICS_DT_S
    flex = np.zeros((num_steps, num_envs))  # leg bend in "crouch units", per env
    groups = np.zeros((num_steps, num_envs), dtype=np.int64)
    for env in range(num_envs):  # event timelines: built once per episode, not on a hot path
        k = 0
        while k < num_steps:
            phases = [  # (duration s, bend at the end); bend interpolates linearly
                (rng.uniform(0.3, 1.0), 0.0),
                (rng.uniform(0.2, 0.6), rng.uniform(0.1, 0.45)),
                (rng.uniform(0.1, 0.4), None),
                (rng.uniform(0.03, 0.15), -rng.uniform(0.0, 0.25)),
                (rng.uniform(0.2, 0.5), None),
                (0.2, 0.0),
            ]
            group = rng.integers(len(_LEG_GROUPS))
            level = flex[k - 1, env] if k else 0.0
            for duration_s, end in phases:
                if k >= num_steps:
                    break
                n = max(1, round(duration_s / dt))
                end = level if end is None else end
                seg = slice(k, min(k + n, num_steps))
                ramp = np.linspace(level, end, n + 1)[1:]
                flex[seg, env] = ramp[: seg.stop - seg.start]
                groups[seg, env] = group
                level, k = end, k + n
    in_group = np.zeros((len(_LEG_GROUPS), constants.NUM_JOINTS))
    for g, legs in enumerate(_LEG_GROUPS):
        in_group[g] = np.isin(_LEGS, legs)
    offsets = flex[..., None] * FLEX_DIRECTION * in_group[groups]
    return _finish(offsets)


def ground_trot(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Open-loop trot (test only): diagonal pairs swing in anti-phase at 1.2-2.5 Hz."""
    shape = (1, num_envs, 1)
    freq, a_swing, a_lift = (
        rng.uniform(*r, shape) for r in ((1.2, 2.5), (0.05, 0.3), (0.1, 0.35))
    )
    diagonal_b = np.isin(_LEGS, (1, 2))  # RF, LH; LF and RH form pair A
    phase = 2 * np.pi * freq * _time(num_steps) + np.pi * diagonal_b
    offsets = a_lift * np.maximum(np.sin(phase), 0.0) * FLEX_DIRECTION
    offsets = offsets + a_swing * np.cos(phase) * IS_HFE
    return _finish(offsets)


def air_multisine(rng: np.random.Generator, num_envs: int, num_steps: int) -> np.ndarray:
    """Six simultaneous sines 0.3-8 Hz of equal peak speed each (test only)."""
    waves, freq = _sines(rng, num_envs, num_steps, 6, (0.3, 8.0))
    speed = rng.uniform(0.3, 1.5, (1, num_envs, constants.NUM_JOINTS, 1))
    amp = np.minimum(speed / (2 * np.pi * freq), 0.25)
    return _finish((amp * waves).sum(axis=-1))


FAMILIES: dict[str, Family] = {
    "air_chirp": Family("air", air_chirp, in_training=True),
    "air_steps": Family("air", air_steps, in_training=True),
    "ground_stance": Family("ground", ground_stance, in_training=True),
    "ground_pushoff": Family("ground", ground_pushoff, in_training=True),
    "ground_trot": Family("ground", ground_trot, in_training=False),
    "air_multisine": Family("air", air_multisine, in_training=False),
}
