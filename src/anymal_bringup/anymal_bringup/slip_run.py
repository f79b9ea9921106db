"""`anymal_slip_test`: the main job. Four nodes, a scenario, a bag, a summary and a plot.

It starts terrain_manager, actuator_net, rl2_controller and anymal_sim as separate processes
(own ROS_DOMAIN_ID, localhost discovery), records every topic into ./bags/<time>/bag (rosbag2,
MCAP, raw CDR via rosbags) from this process, plays the scenario's /cmd_vel schedule
(TwistStamped, each sent `lead_s` ahead and valid from its stamp), starts the lockstep sim, and
at the end of the scenario (or on Ctrl-C) stops the nodes with SIGINT, drains and finalizes the
bag. It then recomputes the summary from the bag on disk (`anymal_analyze` does the same),
checks that every published message was recorded, writes summary.json and slip_test.png next
to the bag and prints one line per friction segment.

The bag is finalized on every exit path the process survives (end, Ctrl-C, SIGTERM, SIGHUP, a
node failure, an exception); the recorder also flushes its MCAP chunk about once a second, so
after a SIGKILL `anymal_analyze --repair` recovers all but the last second. The node processes
die with the launcher (launcher.die_with_parent).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from datetime import datetime
from pathlib import Path

from anymal_bringup import integrity
from anymal_bringup.launcher import default_domain_id
from anymal_bringup.report import format_summary
from anymal_bringup.scenario import Scenario
from anymal_bringup.slip_session import SlipRun

SIM2SIM_NEEDS_TRAINING = (
    "anymal_slip_test: --sim2sim needs the repository's training/ package (not a ROS package, "
    "so a colcon install lacks it): run it from the PyPI setup (setup.sh) or add the "
    "repository root to PYTHONPATH"
)
ACTUATOR_MODELS = ("learned", "ideal_pd", "sea")


def policy_actuator(policy_path: str) -> str:
    """The actuator model a policy was trained with (ideal_pd if it does not say)."""
    from rl2_controller.deployment import default_policy_path

    path = Path(policy_path) if policy_path else default_policy_path()
    meta_path = path / "policy.json" if path.is_dir() else path.with_name("policy.json")
    try:
        actuator = json.loads(meta_path.read_text()).get("actuator", "")
    except (OSError, ValueError):
        return "learned"
    return actuator if actuator in ACTUATOR_MODELS else "ideal_pd"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="anymal_slip_test", description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, help="scenario YAML (default: built-in, 30 s, RI)")
    ap.add_argument("--duration", type=float, help="sim seconds (overrides the scenario)")
    ap.add_argument("--friction", help="0.0|0.1|0.5|1.0|RR|RI|schedule.yaml (overrides)")
    ap.add_argument("--seed", type=int, help="RR/RI seed (overrides the scenario)")
    ap.add_argument(
        "--terrain",
        choices=("flat", "mixed", "boxes", "random_rough", "pyramid_slope", "pyramid_slope_inv"),
        help="ground tile (terrain_manager, difficulty 0.5) the sim loads (default: flat)",
    )
    ap.add_argument("--policy", default="", help="policy dir or .pt (default: shipped RR policy)")
    ap.add_argument("--actuator", default="auto", choices=("auto", *ACTUATOR_MODELS))
    ap.add_argument(
        "--policy-backend", default="auto",
        help="controller's policy evaluation: auto (numpy) | numpy | torchscript | onnx",
    )  # fmt: skip
    ap.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    ap.add_argument("--rtf", type=float, default=1.0, help="realtime mode: real-time factor")
    ap.add_argument("--out", type=Path, help="output dir (default: ./bags/<timestamp>)")
    ap.add_argument("--domain-id", type=int, default=None)
    ap.add_argument("--no-hidden", action="store_true", help="do not record the GRU state")
    ap.add_argument(
        "--isolate-controller", action="store_true",
        help="pin the controller to the last CPU and the other processes to the rest "
        "(lower tick latency, lower real-time factor on 2 cores)",
    )  # fmt: skip
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--video", action="store_true", help="render slip_test.mp4 after the run")
    ap.add_argument("--tf", action="store_true", help="write tf_bag/ (URDF, /tf) after the run")
    ap.add_argument("--sim2sim", action="store_true", help="also run the training env; compare")
    ap.add_argument("--startup-timeout", type=float, default=180.0, help="wall s")
    ap.add_argument("--max-wall", type=float, default=1800.0, help="wall s for the run itself")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON line")
    a = ap.parse_args(argv)
    a.domain_id = default_domain_id() if a.domain_id is None else a.domain_id
    if a.actuator == "auto":
        a.actuator = policy_actuator(a.policy)
    return a


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    try:  # a bad scenario file or override is the user's error: one line, no traceback
        scenario = Scenario.from_yaml(a.scenario) if a.scenario else Scenario()
        scenario = scenario.with_overrides(duration_s=a.duration, friction=a.friction, seed=a.seed)
    except ValueError as exc:
        print(f"anymal_slip_test: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if a.sim2sim and importlib.util.find_spec("training") is None:
        print(SIM2SIM_NEEDS_TRAINING, file=sys.stderr)
        return 2
    out = a.out or Path.cwd() / "bags" / datetime.now().strftime("%Y%m%d_%H%M%S")
    if (out / "bag").exists():
        print(f"anymal_slip_test: {out / 'bag'} exists; choose another --out", file=sys.stderr)
        return 2
    run = SlipRun(scenario, out, a)
    result = run.run()
    summary = result.get("summary")
    if summary and a.sim2sim:
        from anymal_bringup.sim2sim import compare_with_env

        result["sim2sim"] = compare_with_env(scenario, a.policy, a.actuator, summary)
    if summary and (a.video or a.tf):  # after the bag is closed: never slows the lockstep run
        from anymal_bringup.run_outputs import after_run

        result.update(after_run(out / "bag", a.video, a.tf, getattr(run, "data", None)))
    (out / "summary.json").write_text(json.dumps(result, indent=1, default=str))
    if summary:
        print(format_summary(summary))
    if "sim2sim" in result:
        s = result["sim2sim"]
        print(f"sim-to-sim: ROS return {s['ros_return']:.3f}, training env {s['env_return']:.3f}, "
              f"gap {s['gap_pct']:.3f} %")  # fmt: skip
    check = result.get("integrity") or integrity.check({}, None, {}, {}, "no bag")
    ok = result["status"] == "completed" and check["ok"] and summary is not None
    rtf = result.get("real_time_factor")
    if result["status"] == "completed" or result["status"] == "interrupted":
        print(
            f"[slip_test] {result['status']}: "
            + (f"RTF {rtf:.2f}, " if rtf else "")
            + f"{integrity.line(check)}; bag, summary.json, slip_test.png in {out}"
        )
    else:
        print(
            f"[slip_test] FAILED ({result['status']}); {integrity.line(check)}; "
            f"node logs in {out / 'logs'}"
        )
    if a.json:
        print(json.dumps({k: v for k, v in result.items() if k != "node_stats"}, default=str))
    if result["status"] == "interrupted":
        return 130
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
