"""The training reward: the env's thesis-scale terms, reshaped for learning only.

r = Σ bonus terms + k · Σ penalty terms, k ramping from `penalty_scale_start` to 1 (a penalty
curriculum), then max(r, 0) if `clip_reward_at_zero` (legged_gym's only_positive_rewards), then
`termination_penalty` on the step an episode ends by a fall, after the clip as in legged_gym.
Why the last one: with the clip, a robot whose penalties exceed its bonus earns exactly 0 per
step alive, the same as after a fall, so nothing rewards staying up on hard ground; a penalty
that survives the clip restores that (docs/DECISIONS.md V9). The env, its logs and every table
stay on the thesis's scale.
"""

from __future__ import annotations

from collections.abc import Mapping

from anymal_sim.array_namespace import Array, to_float


def training_reward(
    terms: Mapping[str, Array],
    penalties: set[str],
    penalty_scale: float,
    clip_at_zero: bool,
    fell: Array,
    termination_penalty: float = 0.0,
) -> Array:
    """(N,) training reward from the per-term rewards of one step (already x weight x dt);
    numpy or torch, as the terms are.
    """
    bonus = sum(v for k, v in terms.items() if k not in penalties)
    penalty = sum(v for k, v in terms.items() if k in penalties)
    reward = bonus + penalty_scale * penalty  # float arrays: float64 numpy, or torch's
    if clip_at_zero:
        reward = reward.clip(0.0, None)
    return reward + termination_penalty * to_float(fell, reward)
