"""Main job. Until the ROS 2 stack lands this runs a short in-process simulation demo."""

from __future__ import annotations

import json

import numpy as np

from training.locomotion_env import EnvConfig, LocomotionEnv


def main() -> None:
    env = LocomotionEnv(EnvConfig(friction="RI", reset_randomization=None), num_envs=4, seed=0)
    env.reset()
    heights = []
    for _ in range(250):  # 5 s of standing under the ideal PD
        env.step(np.zeros((4, 12)))
        heights.append(env.world.base_height_m.mean())
    print(
        json.dumps(
            {"demo": "standing", "sim_s": 5.0, "mean_base_height_m": float(np.mean(heights))}
        )
    )


if __name__ == "__main__":
    main()
