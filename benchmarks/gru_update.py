"""PPO update time with the compiled GRU (training/fused_gru.py) vs nn.GRU, interleaved.

One rollout of real env data is collected per algorithm; the update then runs on copies of that
same storage with `fused_gru` on and off, alternating `--repeats` times. Times are CPU seconds of
one thread (torch and numba both single-threaded here), so a job beside it on the machine
distorts them less than wall-clock. Last line JSON: per algorithm, median update seconds for
both paths and their ratio.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from training.rl.fused_gru import fused_gru  # noqa: E402
from training.rl.runner import Runner  # noqa: E402
from training.rl.train_config import build_config  # noqa: E402
from training.task.locomotion_env import LocomotionEnv  # noqa: E402


def _update_cpu_s(runner: Runner, storage: object, fused: bool) -> float:
    alg = runner.alg
    alg.storage = copy.deepcopy(storage)
    alg._sequence_gru = fused_gru if fused else None
    saved = copy.deepcopy((runner.model.state_dict(), alg.optimizer.state_dict()))
    t = time.thread_time()
    alg.update()
    spent = time.thread_time() - t
    runner.model.load_state_dict(saved[0])  # every repeat updates the same parameters
    alg.optimizer.load_state_dict(saved[1])
    return spent


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--algos", nargs="+", default=["ppo-rnn-concat", "ppo-rnn-hidden"])
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    torch.set_num_threads(1)
    out: dict[str, dict[str, float]] = {}
    for algo in a.algos:
        cfg = build_config(algo, overrides={"runner": {"num_envs": a.num_envs}})
        with tempfile.TemporaryDirectory() as tmp:
            env = LocomotionEnv(cfg.env, cfg.runner.num_envs, seed=cfg.runner.seed)
            runner = Runner(env, cfg, tmp)
            obs = torch.from_numpy(runner.env.reset())
            runner._rollout(obs)
            storage = copy.deepcopy(runner.alg.storage)
            _update_cpu_s(runner, storage, True)  # warm-up: numba compile or cache load
            times: dict[str, list[float]] = {"fused": [], "nn_gru": []}
            for _ in range(a.repeats):
                times["fused"].append(_update_cpu_s(runner, storage, True))
                times["nn_gru"].append(_update_cpu_s(runner, storage, False))
        med = {k: float(np.median(v)) for k, v in times.items()}
        out[algo] = {
            "update_cpu_s_fused": round(med["fused"], 3),
            "update_cpu_s_nn_gru": round(med["nn_gru"], 3),
            "speedup": round(med["nn_gru"] / med["fused"], 2),
        }
        print(algo, {k: [round(x, 3) for x in v] for k, v in times.items()}, flush=True)
    print(json.dumps({"num_envs": a.num_envs, "threads": 1, **out}))


if __name__ == "__main__":
    main()
