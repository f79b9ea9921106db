"""Flat vs mixed-terrain env throughput and the height-scan cost, in one run.

Env steps use random actions, so robots fall and reset often; blocks of the three envs are
interleaved. Last line JSON: flat/mixed/mixed+scan env_steps_per_s, the mixed/flat ratio, and
the height scan's share of a mixed-terrain env step.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from anymal_sim.batch_world import yaw_from_quat
from terrain_manager.height_scan import height_scan
from terrain_manager.terrain import TerrainConfig
from training.locomotion_env import EnvConfig, LocomotionEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--blocks", type=int, default=3)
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
    actions = rng.uniform(-1, 1, (args.steps, n, 12))
    for env in envs.values():
        env.reset()
        for k in range(10):
            env.step(actions[k])
    rates: dict[str, list[float]] = {k: [] for k in envs}
    scan_ms: list[float] = []
    scan_env = envs["mixed_scan"]
    for _ in range(args.blocks):
        for name, env in envs.items():
            t = time.perf_counter()
            for k in range(args.steps):
                env.step(actions[k])
            rates[name].append(args.steps * n / (time.perf_counter() - t))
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
                "flat_env_steps_per_s": round(med["flat"]),
                "mixed_env_steps_per_s": round(med["mixed"]),
                "mixed_scan_env_steps_per_s": round(med["mixed_scan"]),
                "mixed_over_flat": round(med["mixed"] / med["flat"], 3),
                "height_scan_ms": round(scan, 3),
                "height_scan_share_of_step": round(scan / step_ms, 3),
            }
        )
    )


if __name__ == "__main__":
    main()
