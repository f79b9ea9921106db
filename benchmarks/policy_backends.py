"""Per-call latency of the DeployedPolicy backends for one robot: torchscript, numpy, onnx.

What the controller node pays at 50 Hz for `policy.act(obs)`: one (D,) observation in, one
action out, the GRU state carried inside. The backends are timed interleaved in rounds (each
round: `--calls` calls of every backend in turn), so a job starting beside this on the shared
machine slows all of them alike; the median and 90th percentile are over the per-call times of
all rounds. Last line JSON: per backend, median and p90 µs per call, and the speed-up over
TorchScript. A backend that cannot load (onnxruntime missing) is reported with its reason.

    python benchmarks/policy_backends.py [--policy policies/<name>] [--rounds 20]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from rl2_controller.deployment import default_policy_path  # noqa: E402
from rl2_controller.policy import DeployedPolicy, PolicyLoadError  # noqa: E402

BACKENDS = ("torchscript", "numpy", "onnx")


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--policy", type=Path, default=default_policy_path())
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--calls", type=int, default=200, help="calls per backend per round")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    policies, skipped = {}, {}
    for backend in BACKENDS:
        try:
            policies[backend] = DeployedPolicy.load(a.policy, backend=backend)
        except PolicyLoadError as exc:
            skipped[backend] = str(exc)
    obs = np.random.default_rng(0).normal(
        0.0, 1.0, (a.calls, policies["torchscript"].metadata["obs_dim"])
    )
    times: dict[str, list[float]] = {b: [] for b in policies}
    for pol in policies.values():  # warm-up
        for o in obs[:50]:
            pol.act(o)
    for _ in range(a.rounds):
        for backend, pol in policies.items():
            pol.reset()
            for o in obs:
                t0 = time.perf_counter()
                pol.act(o)
                times[backend].append(time.perf_counter() - t0)
    result: dict = {"policy": str(a.policy), "calls": a.rounds * a.calls, "backends": {}}
    ts_median = float(np.median(times["torchscript"]))
    for backend, t in times.items():
        median = float(np.median(t))
        result["backends"][backend] = {
            "median_us": round(1e6 * median, 1),
            "p90_us": round(1e6 * float(np.percentile(t, 90)), 1),
            "speedup_vs_torchscript": round(ts_median / median, 2),
        }
        print(f"{backend:>12}: median {1e6 * median:7.1f} µs, p90 "
              f"{1e6 * np.percentile(t, 90):7.1f} µs per call")  # fmt: skip
    for backend, why in skipped.items():
        print(f"{backend:>12}: skipped: {why}")
    result["skipped"] = skipped
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
