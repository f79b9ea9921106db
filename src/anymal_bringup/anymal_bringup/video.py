"""`anymal_analyze BAG --video`: an H.264 video of a recorded run, made from the bag alone.

Each frame is the recorded state at that instant of sim time (joint states + odometry pose)
placed into a render-only MuJoCo model with kinematics only (`anymal_sim.render`): nothing is
re-simulated, so the video shows exactly what the bag holds, and any bag with these two topics
can be rendered. The ground is tinted by the friction in force (ice blue at mu = 0, grey-brown
at mu >= 1) and a text overlay gives the sim time, mu, the command and the measured velocity.
Frames are sampled on the sim-time grid at `fps` (25 by default: one frame every 8 physics
steps), so the video plays at real time whatever the run's real-time factor was.

Needs the `video` extra (imageio-ffmpeg, which ships an ffmpeg binary) and a headless GL
backend (MUJOCO_GL=egl by default).
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_bringup import bag_data
from anymal_ros.stamps import stamp_ns
from anymal_sim import lockstep

VIDEO_FPS: int = 25
VIDEO_NAME: str = "slip_test.mp4"
VIDEO_CODEC: str = "libx264"
# x264 settings: "ultrafast" keeps the encoder's CPU (it runs beside the renderer on the same
# cores) far below the rendering time; crf 23 is x264's default quality.
X264_OUTPUT_PARAMS: tuple[str, ...] = ("-preset", "ultrafast", "-crf", "23")
OVERLAY_FONT_PX: int = 13
NO_FFMPEG = "--video needs imageio-ffmpeg: pip install 'anymal-rl2[video]'"


def require_video_topics(data: bag_data.BagData) -> None:
    """Raise a one-line ValueError unless the bag has what a video is made from."""
    missing = [
        bag_data.TOPICS[k]
        for k, arr in (("joint_states", data.q), ("odom", data.pos_w))
        if not len(arr)
    ]
    if missing:
        raise ValueError(
            f"--video needs {bag_data.TOPICS['joint_states']} and {bag_data.TOPICS['odom']}; "
            f"the bag has no {' and no '.join(missing)}"
        )


def read_odom_orientation(bag: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(stamps ns, (N, 4) base quaternions w, x, y, z) of the bag's odometry, in time order.

    For BagData from a `read_bag` that does not keep the pose (`odom_orientation` falls back).
    """
    stamps, quats = [], []
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == bag_data.TOPICS["odom"]]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = bag_data.deserialize(reader, raw, conn.msgtype)
            o = msg.pose.pose.orientation
            stamps.append(stamp_ns(msg.header.stamp))
            quats.append((o.w, o.x, o.y, o.z))
    order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
    return np.asarray(stamps, dtype=np.int64)[order], np.asarray(quats).reshape(-1, 4)[order]


def odom_orientation(bag: str | Path, data: bag_data.BagData) -> tuple[np.ndarray, np.ndarray]:
    """The odometry stamps and quaternions: from `data` when it has them, else from the bag."""
    if len(data.quat_wxyz) and len(data.quat_wxyz) == len(data.odom_ns):
        return data.odom_ns, data.quat_wxyz
    return read_odom_orientation(bag)


def frame_times_ns(start_ns: int, end_ns: int, fps: int = VIDEO_FPS) -> np.ndarray:
    """Sim times of the frames: start, start + 1/fps, ... up to and including end."""
    period_ns = round(1e9 / fps)
    return np.arange(start_ns, end_ns + 1, period_ns, dtype=np.int64)


def _latest(stamps_ns: np.ndarray, t_ns: np.ndarray) -> np.ndarray:
    """Index of the latest sample at or before each time (the first sample before any)."""
    i = np.searchsorted(stamps_ns, t_ns + lockstep.GRID_TOLERANCE_NS, side="right") - 1
    return np.clip(i, 0, stamps_ns.size - 1)


def _friction_at(data: bag_data.BagData, t_ns: int) -> tuple[float, float, float]:
    """(static, dynamic, mujoco mu) in force at t (NaN before the first known value)."""
    row = bag_data.value_at([(r[0], r[1:]) for r in data.friction], t_ns, (np.nan,) * 3)
    return tuple(float(v) for v in row)


def overlay_text(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """Draw `lines` top-left on a darkened box (in place on a copy; returns uint8 RGB)."""
    font = _font()
    line_h = OVERLAY_FONT_PX + 3
    width = int(max(font.getlength(s) for s in lines)) + 10
    height = 6 + line_h * len(lines)
    out = np.array(frame, dtype=np.uint8)
    box = out[4 : 4 + height, 4 : 4 + width]
    box[:] = box // 3  # darken under the text instead of alpha compositing the whole frame
    img = Image.fromarray(out)
    draw = ImageDraw.Draw(img)
    for j, text in enumerate(lines):
        draw.text((9, 6 + j * line_h), text, font=font, fill=(255, 255, 255))
    return np.asarray(img)


@functools.cache
def _font() -> ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=OVERLAY_FONT_PX)


@dataclass
class FramePlan:
    """What each frame shows: state indices and the overlay inputs, one row per frame."""

    t_ns: np.ndarray
    state_i: np.ndarray
    odom_i: np.ndarray


def plan_frames(data: bag_data.BagData, odom_ns: np.ndarray, fps: int = VIDEO_FPS) -> FramePlan:
    """Frame times over the span covered by both joint states and odometry."""
    start = int(max(data.state_ns[0], odom_ns[0]))
    end = int(min(data.state_ns[-1], odom_ns[-1]))
    t = frame_times_ns(start, end, fps)
    return FramePlan(t, _latest(data.state_ns, t), _latest(odom_ns, t))


def iter_frames(
    data: bag_data.BagData,
    odom_ns: np.ndarray,
    quat_wxyz: np.ndarray,
    fps: int = VIDEO_FPS,
    width: int | None = None,
    height: int | None = None,
) -> Iterator[np.ndarray]:
    """Yield the video's RGB frames (H, W, 3) in order."""
    from anymal_sim.render import FRAME_HEIGHT_PX, FRAME_WIDTH_PX, FrameRenderer

    plan = plan_frames(data, odom_ns, fps)
    renderer = FrameRenderer(width or FRAME_WIDTH_PX, height or FRAME_HEIGHT_PX)
    try:
        for t_ns, si, oi in zip(plan.t_ns, plan.state_i, plan.odom_i):
            renderer.set_state(data.pos_w[oi], quat_wxyz[oi], data.q[si])
            static, dynamic, mu = _friction_at(data, int(t_ns))
            cmd = np.asarray(bag_data.value_at(data.cmd, int(t_ns), np.zeros(3)))
            v, w = data.lin_vel_b[oi], data.ang_vel_b[oi]
            lines = [
                f"t {t_ns * 1e-9:6.2f} s   mu {mu:.2f} (static {static:.2f}, dyn {dynamic:.2f})",
                f"cmd   vx {cmd[0]:+.2f}  vy {cmd[1]:+.2f}  wz {cmd[2]:+.2f}",
                f"meas  vx {v[0]:+.2f}  vy {v[1]:+.2f}  wz {w[2]:+.2f}",
            ]
            yield overlay_text(renderer.render(mu), lines)
    finally:
        renderer.close()


def write_mp4(frames: Iterator[np.ndarray], out: str | Path, fps: int = VIDEO_FPS) -> Path:
    """Encode RGB frames (all the same size) to an H.264 MP4 at `fps`; return its path."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise RuntimeError(NO_FFMPEG) from exc
    frames = iter(frames)
    first = next(frames)
    writer = imageio_ffmpeg.write_frames(
        str(out), (first.shape[1], first.shape[0]), fps=fps, codec=VIDEO_CODEC, quality=None,
        output_params=list(X264_OUTPUT_PARAMS), ffmpeg_log_level="error",
    )  # fmt: skip
    writer.send(None)
    try:
        writer.send(np.ascontiguousarray(first))
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()
    return Path(out)


def render_bag_video(
    bag: str | Path,
    out: str | Path | None = None,
    data: bag_data.BagData | None = None,
    fps: int = VIDEO_FPS,
    width: int | None = None,
    height: int | None = None,
) -> Path:
    """Write the video of `bag` (default `<bag dir>/slip_test.mp4`, next to the bag) and return
    its path. `data` skips re-reading the topics `bag_data.read_bag` already loaded.
    """
    import importlib.util

    if importlib.util.find_spec("imageio_ffmpeg") is None:  # fail before reading the bag
        raise RuntimeError(NO_FFMPEG)
    bag = Path(bag)
    data = data if data is not None else bag_data.read_bag(bag)
    require_video_topics(data)
    odom_ns, quat = odom_orientation(bag, data)
    out = Path(out) if out is not None else bag.parent / VIDEO_NAME
    return write_mp4(iter_frames(data, odom_ns, quat, fps, width, height), out, fps)


def render_strip(
    bag: str | Path, out: str | Path, times_s: list[float], tile_px: tuple[int, int] = (320, 180)
) -> Path:
    """A PNG strip of frames at `times_s` (rendered at 3x and downscaled: anti-aliased)."""
    data = bag_data.read_bag(bag)
    require_video_topics(data)
    odom_ns, quat = odom_orientation(bag, data)
    from anymal_sim.render import FrameRenderer

    w, h = tile_px
    renderer = FrameRenderer(3 * w, 3 * h)
    tiles = []
    for t_s in times_s:
        t_ns = np.array([lockstep.seconds_to_ns(t_s)])
        si, oi = _latest(data.state_ns, t_ns)[0], _latest(odom_ns, t_ns)[0]
        renderer.set_state(data.pos_w[oi], quat[oi], data.q[si])
        _s, _d, mu = _friction_at(data, int(t_ns[0]))
        img = Image.fromarray(renderer.render(mu)).resize((w, h), Image.LANCZOS)
        tiles.append(overlay_text(np.asarray(img), [f"t {t_s:.1f} s  mu {mu:.2f}"]))
    renderer.close()
    out = Path(out)
    Image.fromarray(np.concatenate(tiles, axis=1)).save(out, optimize=True)
    return out


def main(argv: list[str] | None = None) -> int:
    """`python -m anymal_bringup.video BAG [OUT]`: the same as `anymal_analyze BAG --video`."""
    import argparse

    ap = argparse.ArgumentParser(prog="anymal_video", description=__doc__.splitlines()[0])
    ap.add_argument("bag", type=Path)
    ap.add_argument("out", type=Path, nargs="?")
    ap.add_argument("--fps", type=int, default=VIDEO_FPS)
    ap.add_argument(
        "--strip", type=float, nargs="+", metavar="T_S",
        help="write a PNG strip of frames at these sim times to OUT instead",
    )  # fmt: skip
    a = ap.parse_args(argv)
    try:
        if a.strip:
            print(render_strip(a.bag, a.out or a.bag.parent / "strip.png", a.strip))
            return 0
        print(render_bag_video(a.bag, a.out, fps=a.fps))
    except (OSError, ValueError, RuntimeError) as exc:
        print(f"anymal_video: {a.bag}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
