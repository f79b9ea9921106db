"""Physics throughput of the MuJoCo Warp backend; last line = JSON naming the device.

    .venv/bin/python benchmarks/gpu_throughput.py                      # cuda if present, else cpu
    .venv/bin/python benchmarks/gpu_throughput.py --device cuda --worlds 1024 4096 16384

Steps N worlds of the project's model (`anymal_sim.warp_world.WarpWorld`, the CPU path's solver
settings) standing on MuJoCo's PD actuators (kp 80, kd 2, target = the default pose), and
reports physics steps/s and policy env steps/s (= worlds x physics steps/s / 4, the env's
decimation) per world count; on CUDA the step is captured in a CUDA graph, as GPU RL stacks
do. The reference figure is the C MuJoCo path (`BatchWorld`) on this machine's CPU threads with
the same model, in the same run.

Then the whole training env on the Warp world (`LocomotionEnv`, `env.backend: warp`) at the
first world count, twice: with `arrays: numpy` (the env's per-step work on the host, one state
copy per physics step) and `arrays: torch` (the device-resident env: state as views of the
device arrays, the per-step math as torch ops there), each with MuJoCo's PD and with the learned
actuator net; and one full PPO iteration of `train.py --backend warp` (rollout + update, both on
`--device`; torch arrays on cuda). Without a CUDA device every GPU figure is "not measured".
Needs the gpu extra (`bash setup.sh --gpu`).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld
from anymal_sim.warp_world import WarpWorld

PD_GAINS = (80.0, 2.0)


def warp_rate(worlds: int, device: str, seconds: float) -> dict[str, float]:
    import warp as wp

    w = WarpWorld(worlds, device, pd_gains=PD_GAINS)
    w.step(np.tile(constants.DEFAULT_JOINT_POS_RAD, (worlds, 1)))  # compile / load the kernels
    step = lambda: w._mjw.step(w._m, w._d)  # noqa: E731 - the bare device step, no host copy
    graph = None
    if device.startswith("cuda"):
        with wp.ScopedDevice(device), wp.ScopedCapture() as capture:
            step()
        graph = capture.graph
    n, t0 = 0, time.perf_counter()
    with wp.ScopedDevice(device):
        while time.perf_counter() - t0 < seconds:
            for _ in range(20):
                wp.capture_launch(graph) if graph is not None else step()
            wp.synchronize_device(device)
            n += 20
    dt = time.perf_counter() - t0
    fell = float(np.mean(w.base_pos_w[:, 2] < 0.3))
    rate = n / dt
    return {
        "worlds": worlds,
        "physics_steps_per_s": rate,
        "env_steps_per_s": worlds * rate / constants.DECIMATION,
        "fallen_share": fell,
    }


def cpu_reference(worlds: int, seconds: float) -> dict[str, float]:
    w = BatchWorld(worlds, nthread=os.cpu_count())
    w.set_pd_mode(*PD_GAINS)
    target = np.tile(constants.DEFAULT_JOINT_POS_RAD, (worlds, 1))
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        w.step(target, nstep=4)
        n += 4
    dt = time.perf_counter() - t0
    return {"worlds": worlds, "physics_steps_per_s": n / dt,
            "env_steps_per_s": worlds * n / dt / constants.DECIMATION}  # fmt: skip


def env_rate(
    worlds: int, device: str, seconds: float, arrays: str, actuator: str
) -> dict[str, float | str]:
    """Policy env steps/s of the training env on the Warp world (numpy or torch arrays)."""
    from actuator_net.factory import make_actuator
    from training.task.env_config import EnvConfig
    from training.task.locomotion_env import LocomotionEnv

    drive = make_actuator(actuator, worlds, device=device if arrays == "torch" else None)
    env = LocomotionEnv(EnvConfig(backend="warp", device=device, arrays=arrays), worlds, drive)
    action = env.reset()[:, : constants.NUM_JOINTS] * 0  # zeros of the env's kind
    env.step(action)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(action)
        n += 1
    rate = worlds * n / (time.perf_counter() - t0)
    return {"worlds": worlds, "arrays": arrays, "actuator": actuator, "env_steps_per_s": rate}


def training_iteration(worlds: int, device: str, steps_per_env: int) -> dict[str, float]:
    """The second of two `train.py --backend warp` iterations (the first compiles and warms)."""
    import csv
    import tempfile

    import yaml

    from training import train

    with tempfile.TemporaryDirectory() as tmp:
        cfg = os.path.join(tmp, "cfg.yaml")
        with open(cfg, "w") as f:
            yaml.safe_dump({"runner": {"num_steps_per_env": steps_per_env}}, f)
        train.main([
            "--algo", "ppo", "--backend", "warp", "--device", device, "--num-envs", str(worlds),
            "--iterations", "2", "--config", cfg, "--out", os.path.join(tmp, "run"),
            "--no-progress",
        ])  # fmt: skip
        with open(os.path.join(tmp, "run", "progress.csv")) as f:
            last = list(csv.DictReader(f))[-1]
    return {
        "worlds": worlds, "samples": worlds * steps_per_env,
        "samples_per_s": float(last["steps_per_s"]),
        "collect_s": float(last["collect_s"]), "update_s": float(last["update_s"]),
    }  # fmt: skip


def main() -> None:
    import warp as wp

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default=None, help="cpu | cuda | cuda:N (default: cuda if any)")
    ap.add_argument("--worlds", type=int, nargs="+", default=None)
    ap.add_argument("--seconds", type=float, default=5.0, help="timed stepping per world count")
    ap.add_argument("--steps-per-env", type=int, default=24, help="rollout of the iteration")
    ap.add_argument("--no-training", action="store_true", help="physics and env only")
    a = ap.parse_args()
    wp.config.quiet = True
    wp.init()
    has_cuda = wp.get_cuda_device_count() > 0
    device = a.device or ("cuda" if has_cuda else "cpu")
    worlds = a.worlds or ([1024, 4096, 16384] if device.startswith("cuda") else [16, 64])
    rows = []
    for n in worlds:
        rows.append(warp_rate(n, device, a.seconds))
        print(f"{device} {n:6d} worlds: {rows[-1]['env_steps_per_s']:12.0f} env steps/s")
    envs = []
    for arrays in ("numpy", "torch"):
        for actuator in ("ideal_pd", "learned"):
            envs.append(env_rate(worlds[0], device, a.seconds, arrays, actuator))
            print(f"{device} {worlds[0]:6d} worlds, whole env, {arrays} arrays, {actuator}: "
                  f"{envs[-1]['env_steps_per_s']:12.0f} env steps/s")  # fmt: skip
    iteration = "skipped (--no-training)"
    if not a.no_training:
        iteration = training_iteration(worlds[0], device, a.steps_per_env)
        print(f"{device} {worlds[0]:6d} worlds, PPO iteration: {iteration['samples_per_s']:.0f} "
              f"samples/s (collect {iteration['collect_s']:.2f} s, update "
              f"{iteration['update_s']:.2f} s)")  # fmt: skip
    ref = cpu_reference(256, a.seconds)
    cpus = os.cpu_count()
    print(f"C MuJoCo, {cpus} CPU threads, 256 worlds: {ref['env_steps_per_s']:.0f} env steps/s")
    result = {
        "device": wp.get_device(device).name if has_cuda or device == "cpu" else device,
        "warp_device": device,
        "warp": rows,
        "cpu_c_mujoco_reference": ref,
        "gpu": "measured" if device.startswith("cuda") else "not measured (no CUDA device)",
        "env": envs,
        "training_iteration": iteration,
        "ppo_update": device,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
