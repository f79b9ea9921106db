"""Train PPO, PPO-RNN-Hidden or PPO-RNN-Concat on the blind ANYmal C task.

Config precedence: code defaults < training/configs/<algo>.yaml < --config file < CLI flags.
A resumed run takes its config from the checkpoint; only budgets and --out may change.

Examples:
    python training/train.py --algo ppo-rnn-concat --friction RR --out runs/concat_rr_s0
    python training/train.py --resume runs/concat_rr_s0 --max-minutes 90
    python training/train.py --init-from runs/concat_rr_s0 --config gait.yaml --steps 10000000
    python training/train.py --backend warp --device cuda --num-envs 4096   # the gpu extra

"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import yaml

from actuator_net.factory import make_actuator
from anymal_sim.warp_world import WarpUnavailableError, check_device
from rl2_controller.checkpoint import load_checkpoint
from rl2_controller.networks import ALGOS
from rl2_controller.observation import OBSERVATIONS
from training.rl.config import (
    ConfigError,
    from_dict,
    non_negative_int,
    positive_float,
    positive_int,
    run_cli,
    to_dict,
)
from training.rl.runner import Runner
from training.rl.train_config import (
    ACTUATORS,
    TrainConfig,
    build_config,
    deep_merge,
    model_architecture,
    validate,
)
from training.task.conditions import FRICTIONS, TERRAINS
from training.task.env_config import BACKENDS, ENV_ARRAYS
from training.task.locomotion_env import LocomotionEnv


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--algo",
        choices=(*ALGOS, "ppo-sensor"),
        default="ppo-rnn-concat",
        help="ppo-sensor = PPO whose observation adds the 187-point height scan (235-D)",
    )
    p.add_argument("--friction", choices=FRICTIONS, default=None, help="training condition")
    p.add_argument("--terrain", choices=TERRAINS, default=None, help="ground (default flat)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--num-envs", type=positive_int, default=None)
    p.add_argument("--steps", type=positive_int, default=None, help="total env steps (samples)")
    p.add_argument("--max-minutes", type=positive_float, default=None, help="wall-clock budget")
    p.add_argument(
        "--iterations", type=non_negative_int, default=None, help="stop after this many (smoke)"
    )
    p.add_argument("--config", default=None, help="YAML overrides (unknown keys are errors)")
    p.add_argument("--resume", default=None, help="checkpoint file or run directory")
    p.add_argument(
        "--out", default=None, help="run directory (default runs/<algo>_<friction>_s<seed>)"
    )
    p.add_argument(
        "--actuator",
        choices=ACTUATORS,
        default="learned",
        help="joint-target-to-torque model: the thesis's learned actuator net (default) or an "
        "ideal PD (Kp 80, Kd 2; the v1 campaign's runs)",
    )
    p.add_argument(
        "--observation",
        choices=tuple(OBSERVATIONS),
        default=None,
        help="actor observation: with_lin_vel (48-D, thesis) or no_lin_vel (45-D, no base "
        "linear velocity)",
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="physics: mujoco (C MuJoCo on the CPU, default) or warp (MuJoCo Warp; the gpu "
        "extra). May change on --resume: where a run steps, not what it learns",
    )
    p.add_argument(
        "--device",
        default=None,
        help="training device: Warp's physics (--backend warp) and the PPO update: cpu (tests) "
        "or cuda / cuda:N (default cpu)",
    )
    p.add_argument(
        "--arrays",
        choices=ENV_ARRAYS,
        default=None,
        help="where the env's per-step state and math live: numpy (host) or torch (on the Warp "
        "device, nothing of the state copied to the host); auto (default): torch on cuda",
    )
    p.add_argument(
        "--init-from",
        default=None,
        help="fine-tune: start from this checkpoint's (or run directory's) model, with this "
        "run's config, a fresh optimizer and its own budget (runner.init_from)",
    )
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def _cli_overrides(a: argparse.Namespace) -> dict[str, Any]:
    runner: dict[str, Any] = {}
    for key, value in (("seed", a.seed), ("num_envs", a.num_envs), ("max_env_steps", a.steps),
                       ("max_minutes", a.max_minutes)):  # fmt: skip
        if value is not None:
            runner[key] = value
    if a.init_from is not None:
        runner["init_from"] = a.init_from
    out: dict[str, Any] = {"runner": runner} if runner else {}
    env: dict[str, Any] = {}
    if a.friction is not None:
        env["friction"] = a.friction
    if a.observation is not None:
        env["observation"] = a.observation
    env.update(_placement(a))
    if a.terrain is not None and a.terrain != "flat":
        env["terrain"] = {"kind": a.terrain}
    if a.algo == "ppo-sensor":
        env["height_scan"] = True
    if env:
        out["env"] = env
    return out


def _placement(a: argparse.Namespace) -> dict[str, str]:
    """The env keys of --backend/--device/--arrays (a --device alone implies warp)."""
    out = {}
    if a.arrays is not None:
        out["arrays"] = a.arrays
    if a.backend is not None:
        out["backend"] = a.backend
    if a.device is not None:
        out["device"] = a.device
        if a.backend is None and a.device != "cpu":
            out["backend"] = "warp"
    return out


def _checkpoint_file(path: Path) -> Path:
    """A checkpoint file, or a run directory's last checkpoint."""
    return path / "checkpoints" / "last.pt" if path.is_dir() else path


def main(argv: list[str] | None = None) -> Runner:
    a = parse_args(argv)
    # Limit BLAS/OpenMP threads before torch spins up its pool (shared 2-core machine).
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    resume_path = None
    if a.resume and a.init_from:
        raise ConfigError("--init-from starts a new run, --resume goes on with one: pick one")
    if a.resume:
        resume_path = _checkpoint_file(Path(a.resume))
        data = load_checkpoint(resume_path)
        saved = data["train_config"]
        budget = {k: v for k, v in _cli_overrides(a).get("runner", {}).items()
                  if k in ("max_env_steps", "max_minutes")}  # fmt: skip
        moved = {"runner": budget, "env": _placement(a)}
        cfg = validate(from_dict(TrainConfig, deep_merge(saved, moved)))
        actuator_name = data["metadata"]["actuator"]
        out = Path(a.out) if a.out else resume_path.parent.parent
    else:
        cfg = build_config(model_architecture(a.algo), a.config, _cli_overrides(a))
        actuator_name = a.actuator
        out = Path(a.out or f"runs/{a.algo}_{cfg.env.friction}_s{cfg.runner.seed}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
    if cfg.env.backend == "warp":  # a missing device is Warp's one-line error, before any model
        check_device(cfg.env.device)
    on_device = cfg.env.device if cfg.env.resolved_arrays == "torch" else None
    drive = make_actuator(actuator_name, cfg.runner.num_envs, device=on_device, error=SystemExit)
    env = LocomotionEnv(cfg.env, cfg.runner.num_envs, actuator=drive, seed=cfg.runner.seed)
    runner = Runner(env, cfg, out, actuator_name)
    if resume_path is not None:
        runner.load(resume_path)
    elif cfg.runner.init_from:
        runner.init_from(_checkpoint_file(Path(cfg.runner.init_from)))
    runner.learn(max_iterations=a.iterations, progress=not a.no_progress)
    print(f"saved {out / 'checkpoints' / 'last.pt'} and export {out / 'policy'}")
    return runner


if __name__ == "__main__":
    run_cli(main, "train.py", errors=(WarpUnavailableError,))
