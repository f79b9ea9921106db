"""Actuator data from a walking policy: the test motions the open-loop excitations cannot make.

The shipped policy walks `LocomotionEnv` (RR friction, random velocity commands, pushes) with
the ground-truth SEA as its actuator, and every physics step's (target, q, q_dot, tau) is logged
in the format of `actuator_net.generate_data` (family "walking_policy", never in training), so
it writes DATA_DIR/<split>_walking.npz beside generate_data's splits and `actuator_net.train` /
`evaluate` pick them up. One episode per robot, as many robots per split as generate_data uses
per family. It lives in training/ because it needs the env and a policy, which the actuator_net
package does not depend on.

    python -m actuator_net.generate_data && python training/experiments/walking_actuator_data.py
    python -m actuator_net.evaluate --test-file data/actuator/test_walking.npz   # walking only
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from actuator_net.config import SPLITS, load_config
from actuator_net.generate_data import LOG_FIELDS
from actuator_net.sea import SeaActuator
from anymal_sim import constants
from rl2_controller.policy import DeployedPolicy
from training import REPO
from training.task.locomotion_env import EnvConfig, LocomotionEnv

FAMILY = "walking_policy"
DEFAULT_POLICY = REPO / "policies" / "ppo_rnn_concat_rr"


class LoggingActuator:
    """An actuator that records every call of the one it wraps, row = physics step."""

    def __init__(self, inner: SeaActuator, num_steps: int) -> None:
        self.inner, self.mujoco_pd_gains = inner, None
        n = inner.num_envs
        shape = (num_steps, n, constants.NUM_JOINTS)
        self.log = {k: np.zeros(shape, dtype=np.float32) for k in LOG_FIELDS}
        self.segment_start = np.zeros((num_steps, n), dtype=bool)
        self.segment_start[0] = True
        self.row = 0

    def reset(self, env_ids: np.ndarray) -> None:
        self.inner.reset(env_ids)
        if 0 < self.row < self.segment_start.shape[0]:
            self.segment_start[self.row, env_ids] = True

    def torques(self, targets: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        tau = self.inner.torques(targets, q, qd)
        if self.row < self.segment_start.shape[0]:
            for key, value in zip(LOG_FIELDS, (targets, q, qd, tau), strict=True):
                self.log[key][self.row] = value
        self.row += 1
        return tau


def walking_episodes(policy_dir: Path, num_envs: int, seconds: float, seed: int) -> dict:
    """Arrays of the generate_data format for `num_envs` robots walking for `seconds`."""
    num_steps = round(seconds / constants.PHYSICS_DT_S)
    drive = LoggingActuator(SeaActuator(num_envs), num_steps)
    env = LocomotionEnv(EnvConfig(friction="RR", nthread=1), num_envs, drive, seed=seed)
    policy = DeployedPolicy.load(policy_dir, backend="torchscript")  # batched TorchScript call
    gru = policy.metadata["gru"]
    h = torch.zeros((gru["layers"], num_envs, gru["hidden_size"]) if gru else (1, num_envs, 1))
    obs = env.reset()
    drive.segment_start[0] = True
    with torch.inference_mode():
        while drive.row < num_steps:
            action, h = policy.module(torch.from_numpy(obs).float(), h)
            obs, *_ = env.step(action.numpy().astype(np.float64))
    out = dict(drive.log)
    out["segment_start"] = drive.segment_start
    out["family"] = np.array([FAMILY] * num_envs)
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--policy", type=Path, default=DEFAULT_POLICY)
    p.add_argument("--splits", nargs="+", default=list(SPLITS), choices=SPLITS)
    p.add_argument("--envs", type=int, default=None, help="default: generate_data's per family")
    p.add_argument("--seed", type=int, default=None, help="default: generate_data's seed")
    p.add_argument("--data-dir", type=Path, default=None, help="default: generate_data's out_dir")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    gen = load_config().generate
    data_dir = a.data_dir or Path(gen.out_dir)
    all_stats = []
    for split in a.splits:
        envs = a.envs or gen.envs_per_family(split)
        seed = 1000 * (SPLITS.index(split) + 1) + (gen.seed if a.seed is None else a.seed)
        data = walking_episodes(a.policy, envs, gen.episode_s, seed)
        policy = a.policy.resolve()
        shown = policy.relative_to(REPO) if policy.is_relative_to(REPO) else policy
        meta = {"family": FAMILY, "split": split, "policy": str(shown), "envs": envs,
                "seconds": gen.episode_s, "seed": seed, "friction": "RR",
                "actuator": "sea"}  # fmt: skip
        data["meta_json"] = np.array(json.dumps(meta))
        out = data_dir / f"{split}_walking.npz"
        data_dir.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out, **data)
        tau = data["tau_nm"].astype(np.float64)
        stats = {**meta, "out": str(out), "samples": int(tau.size),
                 "resets": int(data["segment_start"][1:].sum()),
                 "tau_rms_nm": round(float(np.sqrt(np.mean(tau**2))), 3)}  # fmt: skip
        print(json.dumps(stats))
        all_stats.append(stats)
    return all_stats


if __name__ == "__main__":
    main()
