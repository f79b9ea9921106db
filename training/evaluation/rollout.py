"""Roll a policy out on one test condition: per-episode returns, tracking errors and falls.

K robots run a fixed number of episodes with fixed evaluation seeds, deterministic (mean)
actions, and the GRU state zeroed once at the start of the trial and then carried across episodes
(RL², if the run was trained that way). Returns are on the thesis scale.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from actuator_net.factory import make_actuator
from anymal_sim import constants
from rl2_controller.observation import PROPRIO_OBS_DIM
from terrain_manager.height_scan import height_scan
from training.evaluation.grounds import condition_env_config
from training.evaluation.policy_source import PolicySource, load_policy
from training.evaluation.tables import algo_name, train_label
from training.rl.config import ConfigError
from training.task.locomotion_env import LocomotionEnv

# --height-scan: what a PPO-Sensor policy sees. "flat" is the ablation that asks whether the
# policy uses the terrain's shape: every point reads the ground height under the base.
SCAN_MODES = ("terrain", "flat")
EVAL_SEED = 10_000
RUNS_HELP = "run directories, checkpoint files, policy directories or exported policy.pt files"


def evaluate_run(
    checkpoint: Path | PolicySource,
    condition: str,
    num_envs: int,
    episodes_per_env: int = 1,
    seed: int = EVAL_SEED,
    actuator: str | None = None,
    scan: str = "terrain",
    with_episode_index: bool = False,
) -> dict[str, np.ndarray]:
    """Per-episode returns, tracking errors, falls and walks on three legs (a foot down for less
    than HELD_UP_FOOT_DOWN_FRACTION of the episode) of one policy on one condition.

    `checkpoint`: a run directory, checkpoint file, shipped policy directory or exported .pt
    (training.evaluation.policy_source), or an already loaded PolicySource.
    `actuator` overrides the one the run was trained with (e.g. "sea" for hardware mode).
    `scan="flat"` replaces a PPO-Sensor policy's height scan by `flat_ground_scan`.
    `with_episode_index` adds "robot" and "episode_index" (0 = the robot's first episode).
    """
    source = checkpoint if isinstance(checkpoint, PolicySource) else load_policy(checkpoint)
    meta = source.metadata
    env_cfg = condition_env_config(source.train_config["env"], condition)
    if scan not in SCAN_MODES:
        raise ConfigError(f"scan must be one of {SCAN_MODES}, got {scan!r}")
    if scan == "flat" and not env_cfg.height_scan:
        raise ConfigError(
            f"{source.path}: scan='flat' needs a policy trained with the height scan"
        )
    drive = make_actuator(actuator or source.actuator, num_envs, error=SystemExit)
    env = LocomotionEnv(env_cfg, num_envs, drive, seed=seed)
    actor = source.actor(num_envs)
    carry = meta["rl2_carry_hidden"]
    done_count = np.zeros(num_envs, dtype=int)
    out: dict[str, list] = {"return": [], "lin_vel_error_m_s": [], "fell": [], "three_legged": []}
    robot, episode_index = [], []
    obs = env.reset()  # hidden state starts at zero: the start of the trial
    while done_count.min() < episodes_per_env:
        if scan == "flat":
            obs = flat_ground_scan(env, obs)
        obs, _, term, trunc, info = env.step(actor.act(obs))
        ended = term | trunc
        if not carry:
            actor.reset(ended)
        ep = info.get("episode")
        if ep is not None:
            keep = done_count[ep["env_ids"]] < episodes_per_env
            out["return"] += list(ep["return"][keep])
            out["lin_vel_error_m_s"] += list(ep["lin_vel_error_m_s"][keep])
            out["fell"] += list(ep["fell"][keep].astype(float))
            held = ep["foot_down_fraction"][keep].min(1) < constants.HELD_UP_FOOT_DOWN_FRACTION
            out["three_legged"] += list(held.astype(float))
            robot += list(ep["env_ids"][keep])
            episode_index += list(done_count[ep["env_ids"][keep]])
        done_count += ended
    result = {k: np.asarray(v, dtype=float) for k, v in out.items()}
    if with_episode_index:
        result["robot"] = np.asarray(robot, dtype=int)
        result["episode_index"] = np.asarray(episode_index, dtype=int)
    return result


def flat_ground_scan(env: LocomotionEnv, obs: np.ndarray) -> np.ndarray:
    """`obs` with the height scan of a flat plane at the ground height under each base.

    The policy keeps its height above the ground but loses the terrain's shape; the points read
    the scan's value for that height without observation noise.
    """
    base = env.world.base_pos_w.copy()
    if env.terrain is not None:
        base[:, 2] -= env.terrain.height_at(base[:, 0], base[:, 1])
    out = obs.copy()
    out[:, PROPRIO_OBS_DIM:] = height_scan(None, base, np.zeros(len(base)))
    return out


def checkpoint_of(run: Path) -> Path:
    """A run directory's last checkpoint (a checkpoint file is taken as it is).

    The campaign's view of a run; the evaluation tools read any policy via load_policy.
    """
    return run if run.is_file() else run / "checkpoints" / "last.pt"


def evaluate_runs(
    runs: list[Path],
    conditions: list[str],
    num_envs: int,
    episodes_per_env: int = 1,
    seed: int = EVAL_SEED,
    log: bool = True,
    scan: str = "terrain",
) -> list[dict[str, Any]]:
    """Per-episode results of every run on every condition (condition i uses seed + i)."""
    results = []
    for run in runs:
        source = load_policy(run)
        algo, train = algo_name(source.info), train_label(source.info)
        if scan == "flat":
            algo = f"{algo}-flat-scan"
        for i, cond in enumerate(conditions):
            r = evaluate_run(source, cond, num_envs, episodes_per_env, seed + i, scan=scan)
            results.append({"run": str(run), "algo": algo, "train": train, "test": cond, **r})
            if log:
                print(
                    f"{run} {cond:>4}: return {r['return'].mean():6.2f}  "
                    f"err {r['lin_vel_error_m_s'].mean():.3f} m/s  falls {r['fell'].mean():.2f}  "
                    f"on three legs {r['three_legged'].mean():.2f}"
                )
    return results
