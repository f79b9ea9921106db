"""Wall-clock cost of `anymal_slip_test --video`; last line = JSON.

    .venv/bin/python benchmarks/video_overhead.py [--duration 30] [--out DIR]

One default slip test with --video. `--video` only adds work after the bag is closed (the
render of the bag the slip test has already read), and the slip test times that step itself
(`video_wall_s` in its result), so one run gives both numbers without comparing two runs whose
wall time differs by more than the effect on a shared machine: overhead_pct = video_wall_s /
(wall of the whole command - video_wall_s). Target: <= 30 % for the default 30 s test. The bag
and the video stay in --out (default: a temporary directory) for inspection.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--timeout", type=float, default=1800.0)
    a = ap.parse_args()
    out = a.out or Path(tempfile.mkdtemp(prefix="video_overhead_")) / "run"
    cmd = [sys.executable, "-m", "anymal_bringup.slip_run", "--duration", str(a.duration),
           "--out", str(out), "--json", "--no-plot", "--video"]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
    total = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"slip test failed ({proc.returncode}):\n{proc.stdout[-3000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if "video" not in result:
        raise SystemExit(f"no video: {result.get('video_error')}")
    import imageio_ffmpeg

    frames, secs = imageio_ffmpeg.count_frames_and_secs(result["video"])
    video_s = result["video_wall_s"]
    base = total - video_s
    print(f"slip test {base:.1f} s wall + video {video_s:.1f} s for {frames} frames")
    print(json.dumps({
        "duration_s": a.duration, "slip_test_wall_s": round(base, 2),
        "video_wall_s": video_s, "overhead_pct": round(100 * video_s / base, 1),
        "frames": frames, "video_s": round(secs, 3),
        "ms_per_frame": round(1e3 * video_s / max(frames, 1), 1),
        "video_bytes": Path(result["video"]).stat().st_size,
        "real_time_factor": result.get("real_time_factor"), "cpu_count": os.cpu_count(),
        "loadavg_1min": round(os.getloadavg()[0], 2), "out": str(out),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
