"""Wall-clock cost of `anymal_slip_test --video`; last line = JSON.

    .venv/bin/python benchmarks/video_overhead.py [--duration 30] [--out DIR]

`--video` only adds work after the bag is closed (the render of the bag), so the added wall
clock is measured directly: one default slip test without video (the subprocess' wall time,
start-up included), then `render_bag_video` on its bag in this process. overhead_pct = render
wall / slip-test wall. Target: <= 30 % for the default 30 s test. The bag and the video stay in
--out (default: a temporary directory) for inspection.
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
    out = a.out or Path(tempfile.mkdtemp(prefix="video_overhead_"))
    cmd = [sys.executable, "-m", "anymal_bringup.slip_test", "--duration", str(a.duration),
           "--out", str(out), "--json", "--no-plot"]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
    slip_wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"slip test failed ({proc.returncode}):\n{proc.stdout[-3000:]}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from anymal_bringup.video import VIDEO_FPS, render_bag_video

    t0 = time.perf_counter()
    video = render_bag_video(out / "bag")
    render_wall = time.perf_counter() - t0
    import imageio_ffmpeg

    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(video))
    print(f"slip test {slip_wall:.1f} s wall, video {render_wall:.1f} s for {frames} frames")
    print(json.dumps({
        "duration_s": a.duration, "slip_test_wall_s": round(slip_wall, 2),
        "video_wall_s": round(render_wall, 2), "overhead_pct": round(100 * render_wall
        / slip_wall, 1), "frames": frames, "video_s": round(secs, 3), "fps": VIDEO_FPS,
        "ms_per_frame": round(1e3 * render_wall / max(frames, 1), 1),
        "video_bytes": video.stat().st_size, "cpu_count": os.cpu_count(),
        "loadavg_1min": round(os.getloadavg()[0], 2), "out": str(out),
    }))  # fmt: skip


if __name__ == "__main__":
    main()
