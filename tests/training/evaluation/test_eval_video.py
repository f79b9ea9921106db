"""`evaluate.py --video`: a few robots of a condition rendered side by side, 25 fps of sim time."""

from __future__ import annotations

import pytest

from anymal_sim import constants


def test_two_robots_of_one_condition_render_to_one_tiled_mp4(tiny_run, tmp_path):
    ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the 'video' extra is not installed")
    from anymal_bringup.eval_video import TILE_PX, render_eval_videos
    from anymal_sim.render import FrameRenderer

    try:
        FrameRenderer(16, 16).close()
    except Exception as exc:
        pytest.skip(f"no OpenGL backend for MuJoCo offscreen rendering: {exc}")
    (video,) = render_eval_videos([tiny_run], ["0.1"], 2, tmp_path, seed=0)
    assert video == tmp_path / "videos" / f"{tiny_run.name}_0.1.mp4"
    meta = next(ffmpeg.read_frames(str(video)))
    assert meta["codec"].startswith("h264") and meta["size"] == (2 * TILE_PX[0], TILE_PX[1])
    frames, secs = ffmpeg.count_frames_and_secs(str(video))
    assert frames == round(1.0 / constants.POLICY_DT_S) // 2  # 1 s episode, every 2nd policy step
