"""`anymal_analyze BAG`: the slip-test summary recomputed from a recorded bag (ROS-free).

Everything comes from the bag: joint states, odometry, contacts, joint targets, /cmd_vel, the
friction actually applied by the sim (or the terrain manager's schedule), reset events and, for
a policy with a ground estimator, the controller's ~/ground_estimate (μ̂ beside the true μ).
Per policy step (20 ms) it rebuilds what the training env would have scored, with the training
reward kernels (`rl2_controller.rewards.reward_terms`), so "return" is on the thesis's scale.
Per friction segment it reports the mean velocity-tracking error, falls, foot-slip distance,
return, and at each change of μ (`anymal_bringup.adaptation`): the recovery time (until the
tracking error stays below `threshold_m_s` for 1 s; "not recovered" otherwise) and, with an
estimator, the identification time (until |μ̂ − μ| < 0.1 holds for 0.5 s). The time above the
threshold uses the centred `window_s` moving average of the error.

Other participants of the domain may have published into the bag: a message of another type
on a project topic, one that does not decode, does not carry the 12 joints or has a stamp that
is no sim time (negative, off the 5 ms grid, later than the last /clock) is skipped and counted
in `BagData.skipped` (`summary["skipped"]`), never allowed to end the analysis.
`--repair BAG` rebuilds metadata.yaml (and the MCAP footer) of a bag whose writer was killed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from anymal_bringup.bag_data import read_bag
from anymal_bringup.report import format_summary
from anymal_bringup.scoring import ADAPT_THRESHOLD_M_S, ADAPT_WINDOW_S, summarize


def main(argv: list[str] | None = None) -> int:
    """CLI: print the summary of BAG (and its JSON with --json)."""
    ap = argparse.ArgumentParser(prog="anymal_analyze", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path, help="rosbag2 directory (MCAP or sqlite3)")
    ap.add_argument("--threshold", type=float, default=ADAPT_THRESHOLD_M_S)
    ap.add_argument("--window", type=float, default=ADAPT_WINDOW_S)
    ap.add_argument("--json", type=Path, help="also write the summary JSON here")
    ap.add_argument("--plot", type=Path, help="also write the PNG plot here")
    ap.add_argument("--video", action="store_true", help="also write <bag dir>/slip_test.mp4")
    ap.add_argument(
        "--repair", action="store_true", help="first finalize a bag whose writer was killed"
    )
    a = ap.parse_args(argv)
    if a.repair:
        from anymal_bringup.bag_repair import repair_bag

        try:
            done = repair_bag(a.bag)
        except (OSError, ValueError) as exc:
            print(f"anymal_analyze: cannot repair {a.bag}: {exc}", file=sys.stderr)
            return 1
        print(f"anymal_analyze: repaired {a.bag}: {done}", file=sys.stderr)
    try:
        data = read_bag(a.bag)
        if a.video:
            from anymal_bringup.video import require_video_topics

            require_video_topics(data)
        summary = summarize(data, a.threshold, a.window)
    except Exception as exc:  # noqa: BLE001 - any unreadable bag: one clear line, exit 1
        hint = "" if (a.bag / "metadata.yaml").is_file() else " (no metadata.yaml: try --repair)"
        print(f"anymal_analyze: {a.bag}: {exc}{hint}", file=sys.stderr)
        return 1
    print(format_summary(summary))
    if summary["skipped"]:
        print(f"skipped (not the run's, or unreadable): {summary['skipped']}")
    if a.json:
        a.json.write_text(json.dumps(summary, indent=1))
    if a.plot:
        from anymal_bringup.plot import plot_run

        plot_run(data, summary, a.plot)
    if a.video:
        from anymal_bringup.video import render_bag_video

        print(f"video: {render_bag_video(a.bag, data=data)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
