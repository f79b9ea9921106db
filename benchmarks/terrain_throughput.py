"""Flat vs mixed-terrain env throughput and the height-scan cost, in one run.

Env steps use random actions by default, so robots fall, lie on the ground and reset often: the
situation of early training. `--policy DIR` drives every env with an exported policy instead
(deterministic mean actions, batched, computed outside the timed env steps): the situation of a
run that has learned to walk. Blocks of the three envs are interleaved. Last line JSON:
flat/mixed/mixed+scan env_steps_per_s, the mixed/flat ratio, and the height scan's share of a
mixed-terrain env step.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from anymal_sim.world_readings import yaw_from_quat
from terrain_manager.height_scan import height_scan
from terrain_manager.terrain import TerrainConfig
from training.task.locomotion_env import EnvConfig, LocomotionEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--blocks", type=int, default=3)
    p.add_argument("--policy", default=None, help="exported policy dir (default: random actions)")
    args = p.parse_args()
    n = args.num_envs
    mixed = TerrainConfig(kind="mixed")
    envs = {
        "flat": LocomotionEnv(EnvConfig(friction="1.0", nthread=args.threads), n, seed=0),
        "mixed": LocomotionEnv(EnvConfig(friction="1.0", nthread=args.threads, terrain=mixed), n),
        "mixed_scan": LocomotionEnv(
            EnvConfig(friction="1.0", nthread=args.threads, terrain=mixed, height_scan=True), n
        ),
    }
    rng = np.random.default_rng(0)
    random_actions = rng.uniform(-1, 1, (args.steps, n, 12))
    drivers = {k: _driver(args.policy, n, random_actions) for k in envs}
    for name, env in envs.items():
        obs = env.reset()
        for _ in range(10):
            obs = env.step(drivers[name](obs))[0]
    rates: dict[str, list[float]] = {k: [] for k in envs}
    scan_ms: list[float] = []
    scan_env = envs["mixed_scan"]
    for _ in range(args.blocks):
        for name, env in envs.items():
            obs, spent = env._obs, 0.0
            for _ in range(args.steps):
                action = drivers[name](obs)
                t = time.perf_counter()
                obs = env.step(action)[0]
                spent += time.perf_counter() - t
            rates[name].append(args.steps * n / spent)
        w = scan_env.world
        pos, yaw = w.base_pos_w, yaw_from_quat(w.base_quat_wxyz)
        t = time.perf_counter()
        for _ in range(args.steps):
            height_scan(scan_env.terrain, pos, yaw)
        scan_ms.append((time.perf_counter() - t) / args.steps * 1e3)
    med = {k: float(np.median(v)) for k, v in rates.items()}
    step_ms = n / med["mixed_scan"] * 1e3
    scan = float(np.median(scan_ms))
    print({k: [round(x) for x in v] for k, v in rates.items()})
    print(
        json.dumps(
            {
                "num_envs": n,
                "threads": args.threads,
                "actions": "random" if args.policy is None else f"policy {args.policy}",
                "flat_env_steps_per_s": round(med["flat"]),
                "mixed_env_steps_per_s": round(med["mixed"]),
                "mixed_scan_env_steps_per_s": round(med["mixed_scan"]),
                "mixed_over_flat": round(med["mixed"] / med["flat"], 3),
                "height_scan_ms": round(scan, 3),
                "height_scan_share_of_step": round(scan / step_ms, 3),
            }
        )
    )


def _driver(policy_dir: str | None, n: int, random_actions: np.ndarray):  # noqa: ANN202
    """obs (n, D) -> actions (n, 12): a batched exported policy (blind 48-D obs), or random."""
    if policy_dir is None:
        step = iter(range(10**9))
        return lambda obs: random_actions[next(step) % len(random_actions)]
    from rl2_controller.policy import DeployedPolicy

    meta = DeployedPolicy.load(policy_dir, backend="torchscript").metadata
    module = torch.jit.load(f"{policy_dir}/policy.pt")
    gru = meta["gru"]
    h = [torch.zeros(gru["layers"], n, gru["hidden_size"]) if gru else torch.zeros(1, n, 1)]

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            a, h[0] = module(torch.from_numpy(obs[:, :48]).float(), h[0])
        return a.numpy().astype(np.float64)

    return act


if __name__ == "__main__":
    main()
