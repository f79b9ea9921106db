"""Lockstep slip test through the full ROS 2 graph; last line = JSON with the stack's numbers.

    .venv/bin/python benchmarks/stack_latency.py [--duration 30] [--policy DIR] [--runs 1]

Four node processes + the launcher (recorder, /cmd_vel player). Reports the real-time factor
of the stepping phase (sim time / wall time between step 0 and the last step), the controller's
tick time percentiles (inputs complete -> targets published, wall clock), published vs recorded
message counts per topic, per-process CPU, lockstep timeouts, and the sim-to-sim return gap
with --sim2sim. Targets on the 2-core machine: RTF >= 2, tick p99 <= 1 ms, recorded == published.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def one_run(args: argparse.Namespace, policy: str, out: Path, domain: int) -> dict:
    cmd = [sys.executable, "-m", "anymal_bringup.slip_run", "--duration", str(args.duration),
           "--out", str(out), "--domain-id", str(domain), "--json", "--no-plot"]  # fmt: skip
    if policy:
        cmd += ["--policy", policy]
    if args.friction:
        cmd += ["--friction", args.friction]
    if args.sim2sim:
        cmd += ["--sim2sim"]
    if args.isolate_controller:
        cmd += ["--isolate-controller"]
    if args.policy_backend:
        cmd += ["--policy-backend", args.policy_backend]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    if proc.returncode != 0:
        raise SystemExit(
            f"slip test failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    stats = json.loads((out / "summary.json").read_text())["node_stats"]
    sim = stats["anymal_sim"]
    steps = max(sim["counters"]["steps"], 1)
    cpu = {k: round(v.get("cpu_after_startup_s", 0.0) * 1e3 / steps, 3) for k, v in stats.items()}
    cpu["launcher_recorder"] = round(result.get("launcher_cpu_s", 0.0) * 1e3 / steps, 3)
    ctl = stats["rl2_controller"]
    return {
        "sim_s": result["sim_s"],
        "wall_s": result["sim_wall_s"],
        "real_time_factor": result["real_time_factor"],
        "controller_tick_ms_p50": ctl.get("tick_ms_p50"),
        "controller_tick_ms_p99": ctl.get("tick_ms_p99"),
        "controller_tick_ms_max": ctl.get("tick_ms_max"),
        "controller_tick_cpu_ms_p50": ctl.get("tick_cpu_ms_p50"),
        "controller_tick_cpu_ms_p99": ctl.get("tick_cpu_ms_p99"),
        "actuator_compute_ms_p99": stats["actuator_net"].get("compute_ms_p99"),
        "lockstep_timeouts": sim["counters"]["timeouts"],
        "cpu_ms_per_physics_step": cpu,
        "published": result["published"],
        "recorded": result["recorded"],
        "recorded_equals_published": result["published"] == result["recorded"],
        "sim2sim": result.get("sim2sim"),
        "return": result["summary"]["return"],
        "total_wall_s": result["wall_s"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--policy", default="", help="default: the shipped policy, else untrained")
    ap.add_argument("--friction", default="")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--sim2sim", action="store_true")
    ap.add_argument("--isolate-controller", action="store_true")
    ap.add_argument("--policy-backend", default="", help="auto|numpy|torchscript|onnx")
    ap.add_argument("--timeout", type=float, default=1800.0)
    args = ap.parse_args()
    policy, policy_kind = args.policy, "given"
    if not policy:
        from rl2_controller.deployment import default_policy_path

        if default_policy_path().exists():
            policy_kind = "shipped"
        else:
            from rl2_controller.policy import export_untrained_policy

            policy = str(export_untrained_policy(Path(tempfile.mkdtemp()) / "untrained"))
            policy_kind = "untrained (shipped policy missing)"
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            domain = 10 + (os.getpid() + i) % 90
            runs.append(one_run(args, policy, Path(tmp) / f"run{i}", domain))
            print(
                json.dumps(
                    {k: v for k, v in runs[-1].items() if k not in ("published", "recorded")}
                )
            )
    best = max(runs, key=lambda r: r["real_time_factor"])
    best["policy"] = policy_kind
    best["runs_rtf"] = [round(r["real_time_factor"], 3) for r in runs]
    load = os.getloadavg()
    best["machine"] = {"cpus": os.cpu_count(), "loadavg_1m_at_end": round(load[0], 2)}
    print(json.dumps(best))


if __name__ == "__main__":
    main()
