"""Cost of the learned actuator net per physics step, and its effect on env throughput.

    python benchmarks/actuator_throughput.py [--num-envs 256] [--torch-threads 1]

1. `us_per_physics_step`: one LearnedActuator.torques call for num_envs x 12 joints (input
   checks, history update, MLP, clip): median over timed blocks of the calling thread's CPU
   time, torch on --torch-threads threads (1 = one core); `us_per_physics_step_wall` is the
   wall-clock figure, which on a shared machine also includes other processes' time slices.
   The ground-truth SEA model is timed the same way.
2. `env_throughput_ratio`: LocomotionEnv policy steps/s with the learned net as actuator (4 net
   calls + 4 MuJoCo calls per policy step) over the same env with the ideal PD run inside
   MuJoCo (one call for 4 substeps), measured alternately in the same process.
The last line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch

from actuator_net.ideal_pd import IdealPD
from actuator_net.net import LearnedActuator
from actuator_net.sea import SeaActuator
from anymal_sim import constants


def time_actuator(act, num_envs: int, calls: int = 200, blocks: int = 7) -> tuple[float, float]:
    """Median (thread CPU, wall) microseconds per torques() call on near-default inputs.

    With torch on one thread every operation runs on the calling thread, so its CPU time is
    the cost on one core; wall time also counts time the OS gave that core to other processes.
    """
    rng = np.random.default_rng(0)
    target = constants.DEFAULT_JOINT_POS_RAD + rng.normal(0, 0.1, (num_envs, 12))
    q = constants.DEFAULT_JOINT_POS_RAD + rng.normal(0, 0.1, (num_envs, 12))
    qd = rng.normal(0, 1.0, (num_envs, 12))
    for _ in range(50):
        act.torques(target, q, qd)
    cpu, wall = [], []
    for _ in range(blocks):
        c0, w0 = time.thread_time(), time.perf_counter()
        for _ in range(calls):
            act.torques(target, q, qd)
        cpu.append((time.thread_time() - c0) / calls * 1e6)
        wall.append((time.perf_counter() - w0) / calls * 1e6)
    return float(np.median(cpu)), float(np.median(wall))


def env_steps_per_s(env, steps: int) -> float:
    action = np.zeros((env.num_envs, 12))
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return env.num_envs * steps / (time.perf_counter() - t0)


def env_ratio(num_envs: int, steps: int, rounds: int) -> dict:
    from training.task.locomotion_env import EnvConfig, LocomotionEnv

    envs = {
        "pd": LocomotionEnv(EnvConfig(), num_envs, actuator=IdealPD()),
        "net": LocomotionEnv(EnvConfig(), num_envs, actuator=LearnedActuator(num_envs)),
    }
    rates: dict[str, list[float]] = {k: [] for k in envs}
    for env in envs.values():
        env.reset()
        env_steps_per_s(env, 10)  # warm-up
    for _ in range(rounds):  # alternate so load changes on the machine hit both alike
        for name, env in envs.items():
            rates[name].append(env_steps_per_s(env, steps))
    pd, net = float(np.median(rates["pd"])), float(np.median(rates["net"]))
    return {
        "env_num_envs": num_envs,
        "env_steps_per_s_pd": round(pd, 1),
        "env_steps_per_s_net": round(net, 1),
        "env_throughput_ratio": round(net / pd, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument("--env-steps", type=int, default=50, help="policy steps per round")
    parser.add_argument("--env-rounds", type=int, default=3)
    parser.add_argument("--skip-env", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.torch_threads)
    n = args.num_envs
    net_cpu, net_wall = time_actuator(LearnedActuator(n), n)
    sea_cpu, _ = time_actuator(SeaActuator(n), n, calls=20)
    result = {
        "joints": n * constants.NUM_JOINTS,
        "num_envs": n,
        "torch_threads": torch.get_num_threads(),
        "us_per_physics_step": round(net_cpu, 1),
        "us_per_physics_step_wall": round(net_wall, 1),
        "us_per_physics_step_sea_ground_truth": round(sea_cpu, 1),
    }
    print(
        f"learned net: {result['us_per_physics_step']} us CPU ({net_wall:.1f} us wall) per "
        f"physics step for {result['joints']} joints"
    )
    if not args.skip_env:
        result.update(env_ratio(n, args.env_steps, args.env_rounds))
    result.update(
        cpu_count=os.cpu_count(),
        load_avg_1min=round(os.getloadavg()[0], 2),
        python=platform.python_version(),
        torch=torch.__version__,
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
