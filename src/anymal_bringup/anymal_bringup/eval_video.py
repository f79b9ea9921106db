"""`training/evaluate.py --video N`: one MP4 per (run, condition), N robots side by side.

The first N robots of a fresh evaluation env (same condition set-up, actuator and deterministic
policy as `evaluate_run`, seed + condition index) walk one episode; their states are recorded
each policy step and rendered afterwards (`anymal_sim.render`, kinematics only) at 25 fps,
one tile per robot, the ground of each tile tinted by that robot's friction. The evaluation's
numbers are not affected: this is a separate, short rollout.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from anymal_bringup.video import VIDEO_FPS, overlay_text, write_mp4
from anymal_sim import constants

TILE_PX: tuple[int, int] = (320, 192)


def rollout_states(
    checkpoint: Path, condition: str, num_robots: int, seed: int
) -> tuple[dict[str, np.ndarray], object]:
    """(per-policy-step arrays (T, N, ...), the env's height field or None) for one episode."""
    from actuator_net.factory import make_actuator
    from rl2_controller.checkpoint import load_checkpoint, model_from_checkpoint
    from training.evaluation.grounds import condition_env_config
    from training.task.locomotion_env import LocomotionEnv

    data = load_checkpoint(checkpoint)
    meta = data["metadata"]
    env_cfg = condition_env_config(data["train_config"]["env"], condition)
    drive = make_actuator(meta["actuator"], num_robots)
    env = LocomotionEnv(env_cfg, num_robots, drive, seed=seed)
    model = model_from_checkpoint(data, num_robots).eval()
    rows: dict[str, list] = {k: [] for k in ("pos", "quat", "q", "mu", "cmd", "v")}
    obs = env.reset()
    with torch.inference_mode():
        for _ in range(env.max_episode_steps):
            w = env.world
            now = {
                "pos": w.base_pos_w, "quat": w.base_quat_wxyz, "q": w.joint_pos_rad,
                "mu": w.ground_friction(), "cmd": env.commands.command, "v": w.base_lin_vel_b,
            }  # fmt: skip
            for key, value in now.items():
                rows[key].append(np.array(value, copy=True))
            mean, _ = model.step(model.normalizer(torch.from_numpy(obs)))
            obs, _, term, trunc, _info = env.step(mean.numpy())
            if not meta["rl2_carry_hidden"]:
                model.reset(torch.from_numpy(term | trunc))
    return {k: np.stack(v) for k, v in rows.items()}, env.world.terrain


def render_states_video(
    states: dict[str, np.ndarray], out: Path, terrain: object = None, fps: int = VIDEO_FPS
) -> Path:
    """Tile the robots of `states` side by side, one frame per 1/fps of sim time."""
    from anymal_sim.render import FrameRenderer

    steps = states["pos"].shape[0]
    every = max(
        round(1.0 / (fps * constants.POLICY_DT_S)), 1
    )  # 2 policy steps per frame at 25 fps
    renderer = FrameRenderer(*TILE_PX, terrain=terrain)

    def frames():
        for t in range(0, steps, every):
            tiles = []
            for i in range(states["pos"].shape[1]):
                renderer.set_state(states["pos"][t, i], states["quat"][t, i], states["q"][t, i])
                mu, cmd, v = states["mu"][t, i], states["cmd"][t, i], states["v"][t, i]
                text = [f"robot {i}  t {t * constants.POLICY_DT_S:5.2f} s  mu {mu:.2f}",
                        f"cmd vx {cmd[0]:+.2f}  meas {v[0]:+.2f}"]  # fmt: skip
                tiles.append(overlay_text(renderer.render(mu), text))
            yield np.concatenate(tiles, axis=1)

    try:
        return write_mp4(frames(), out, fps)
    finally:
        renderer.close()


def render_eval_videos(
    runs: list[Path], conditions: list[str], num_robots: int, out_dir: Path, seed: int
) -> list[Path]:
    """`<out_dir>/videos/<run>_<condition>.mp4` for every run and condition; their paths."""
    from training.evaluation.rollout import checkpoint_of

    videos = []
    (out_dir / "videos").mkdir(parents=True, exist_ok=True)
    for run in runs:
        for i, cond in enumerate(conditions):
            states, terrain = rollout_states(checkpoint_of(run), cond, num_robots, seed + i)
            name = f"{Path(run).resolve().name}_{cond}.mp4"
            videos.append(render_states_video(states, out_dir / "videos" / name, terrain))
            print(f"video: {videos[-1]}")
    return videos
