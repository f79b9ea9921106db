"""After a slip-test run: the optional outputs rendered from its closed bag (video, TF bag)."""

from __future__ import annotations

import sys
from pathlib import Path

from anymal_bringup import bag_data
from anymal_bringup.tf_bag import write_tf_bag
from anymal_bringup.video import render_bag_video


def after_run(
    bag: Path, video: bool = True, tf: bool = False, data: bag_data.BagData | None = None
) -> dict[str, object]:
    """`anymal_slip_test --video/--tf`: the outputs' paths and wall times, or why one failed
    (one line each); a failed render must not lose the run's summary. `data`: the bag as the
    slip test already read it (saves reading it again).
    """
    import time

    result: dict[str, object] = {}
    jobs = {"video": render_bag_video} if video else {}
    if tf:
        jobs["tf_bag"] = write_tf_bag
    for key, job in jobs.items():
        t0 = time.perf_counter()
        try:
            result[key] = str(job(bag, data=data))
        except Exception as exc:  # no GL backend, no ffmpeg, a bag without states, ...
            result[f"{key}_error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            print(f"[slip_test] {key} failed: {result[f'{key}_error']}", file=sys.stderr)
        result[f"{key}_wall_s"] = round(time.perf_counter() - t0, 3)
    return result
