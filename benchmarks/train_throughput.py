"""End-to-end training throughput (rollout + PPO update) vs the env alone, same env, same run.

(a) env: LocomotionEnv.step with random actions, timed over `--env-steps` steps;
(b) train: full Runner iterations (policy inference, storage, GAE, PPO update) after one warm-up.
The blocks alternate `--repeats` times and medians are compared, so load from other processes
on the machine hits both. Last line: JSON with train_steps_per_s, env_steps_per_s, ratio,
and the update's share of an iteration.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from training.rl.runner import Runner  # noqa: E402
from training.rl.train_config import build_config  # noqa: E402
from training.task.locomotion_env import LocomotionEnv  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--algo", default="ppo-rnn-concat")
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--steps-per-env", type=int, default=128)
    p.add_argument("--env-steps", type=int, default=128)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--friction", default="RR")
    a = p.parse_args()
    cfg = build_config(a.algo, overrides={
        "env": {"friction": a.friction},
        "runner": {"num_envs": a.num_envs, "num_steps_per_env": a.steps_per_env},
    })  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        env = LocomotionEnv(cfg.env, cfg.runner.num_envs, seed=cfg.runner.seed)
        runner = Runner(env, cfg, tmp)
        env = runner.env
        rng = np.random.default_rng(0)
        obs = torch.from_numpy(env.reset())
        env.randomize_episode_progress()
        env_rates, train_rates, update_share, threads_used = [], [], [], []
        runner._rollout(obs)  # warm-up (allocations, first GRU calls)
        runner.alg.update()
        for _ in range(a.repeats):
            actions = rng.normal(0, 1, (a.env_steps, a.num_envs, 12))
            t = time.perf_counter()
            for k in range(a.env_steps):
                env.step(actions[k])
            env_rates.append(a.env_steps * a.num_envs / (time.perf_counter() - t))
            t0 = time.perf_counter()
            obs = runner._rollout(torch.from_numpy(env._obs))
            t1 = time.perf_counter()
            threads_used.append(int(runner.update()["update_threads"]))
            t2 = time.perf_counter()
            train_rates.append(a.steps_per_env * a.num_envs / (t2 - t0))
            update_share.append((t2 - t1) / (t2 - t0))
    env_sps, train_sps = float(np.median(env_rates)), float(np.median(train_rates))
    print(json.dumps({
        "algo": a.algo, "num_envs": a.num_envs, "steps_per_env": a.steps_per_env,
        "torch_threads": torch.get_num_threads(),
        "update_threads": cfg.runner.update_threads, "update_threads_used": threads_used,
        "fused_gru": cfg.ppo.fused_gru, "cpu_count": os.cpu_count(),
        "load_avg_1min": os.getloadavg()[0],
        "env_steps_per_s": round(env_sps), "train_steps_per_s": round(train_sps),
        "ratio": round(train_sps / env_sps, 3),
        "update_share": round(float(np.median(update_share)), 3),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
