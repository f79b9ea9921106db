"""Raw MuJoCo physics vs the full LocomotionEnv, same model, same envs, same run.

(a) raw: mujoco.batch stepping of the same ANYmal C model with PD-in-MuJoCo, nothing else,
    counted as policy steps (physics steps / 4);
(b) env: LocomotionEnv.step with random actions (observations, rewards, resets, actuator).
Blocks of (a) and (b) are interleaved and the medians compared, so machine noise hits both.
Last line: {"num_envs", "threads", "raw_policy_steps_per_s", "env_steps_per_s", "ratio"}.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import mujoco
import mujoco.batch
import numpy as np

from anymal_sim import constants
from anymal_sim.model import build_model, set_actuator_mode
from training.task.locomotion_env import EnvConfig, LocomotionEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=100, help="policy steps per timed block")
    p.add_argument("--blocks", type=int, default=5)
    p.add_argument("--friction", default="RR")
    args = p.parse_args()
    n = args.num_envs
    rng = np.random.default_rng(0)

    env = LocomotionEnv(EnvConfig(friction=args.friction, nthread=args.threads), n, seed=0)
    env.reset()

    model = build_model()
    set_actuator_mode(model, constants.PD_KP_NM_PER_RAD, constants.PD_KD_NM_S_PER_RAD)
    batch = mujoco.batch.Batch(model, n, nthread=args.threads, persistent=True)
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    friction = batch.expand("geom_friction")
    ground = model.geom(constants.GROUND_GEOM).id

    actions = rng.uniform(-1, 1, (args.steps, n, constants.NUM_JOINTS))
    targets = constants.joint_targets_from_action(actions)

    def raw_block() -> float:
        # Start from the env's current states and frictions so both simulate the same contacts.
        qpos[:] = env.world._qpos
        qvel[:] = env.world._qvel
        friction[:, ground, 0] = env.world.ground_friction()
        batch.forward()
        t = time.perf_counter()
        for k in range(args.steps):
            ctrl[:] = targets[k]
            batch.step(nstep=constants.DECIMATION)
        return args.steps * n / (time.perf_counter() - t)

    def env_block() -> float:
        t = time.perf_counter()
        for k in range(args.steps):
            env.step(actions[k])
        return args.steps * n / (time.perf_counter() - t)

    raw_block(), env_block()  # warm-up
    raw, full = [], []
    for _ in range(args.blocks):
        raw.append(raw_block())
        full.append(env_block())
    raw_s, env_s = float(np.median(raw)), float(np.median(full))
    print(f"machine: {platform.processor() or platform.machine()}, mujoco {mujoco.__version__}")
    print(f"raw blocks: {[round(x) for x in raw]}  env blocks: {[round(x) for x in full]}")
    print(f"env diverged worlds during the run: {env.diverged_count}")
    print(
        json.dumps(
            {
                "num_envs": n,
                "threads": batch.nthread,
                "raw_policy_steps_per_s": round(raw_s),
                "env_steps_per_s": round(env_s),
                "ratio": round(env_s / raw_s, 3),
            }
        )
    )


if __name__ == "__main__":
    main()
