"""Train PPO, PPO-RNN-Hidden or PPO-RNN-Concat on the blind ANYmal C task.

Config precedence: code defaults < training/configs/<algo>.yaml < --config file < CLI flags.
A resumed run takes its config from the checkpoint; only budgets and --out may change.

Examples:
    python training/train.py --algo ppo-rnn-concat --friction RR --out runs/concat_rr_s0
    python training/train.py --resume runs/concat_rr_s0 --max-minutes 90

"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

import yaml

from rl2_controller.checkpoint import load_checkpoint
from rl2_controller.networks import ALGOS, default_model
from rl2_controller.observation import OBSERVATIONS
from training.config import (
    ConfigError,
    check_range,
    from_dict,
    load_yaml,
    non_negative_int,
    positive_float,
    positive_int,
    run_cli,
    to_dict,
)
from training.runner import Runner, TrainConfig

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
FRICTIONS = ("0.0", "0.1", "0.5", "1.0", "RR", "RI")
ACTUATORS = ("ideal_pd", "learned")  # what a policy can be trained with
EVAL_ACTUATORS = (*ACTUATORS, "sea")  # sea = the ground-truth drive model ("hardware mode")
TERRAINS = ("flat", "mixed", "boxes", "random_rough", "pyramid_slope", "pyramid_slope_inv")

# Settings that only make sense in a range: (low, high, low excluded). A zero or negative budget,
# clip range or learning rate does not fail where it is read, it trains nothing or garbage.
RANGES: dict[str, tuple[float, float, bool]] = {
    "runner.num_envs": (0, float("inf"), True),
    "runner.num_steps_per_env": (0, float("inf"), True),
    "runner.max_env_steps": (0, float("inf"), True),
    "runner.max_minutes": (0, float("inf"), True),
    "runner.save_interval_minutes": (0, float("inf"), False),  # 0: save every iteration
    "runner.torch_threads": (0, float("inf"), True),
    "runner.update_threads": (0, float("inf"), True),
    "runner.command_scale_ramp_env_steps": (0, float("inf"), False),
    "runner.penalty_scale_ramp_env_steps": (0, float("inf"), False),
    "ppo.num_learning_epochs": (0, float("inf"), True),
    "ppo.num_mini_batches": (0, float("inf"), True),
    "ppo.clip_param": (0, float("inf"), True),
    "ppo.gamma": (0, 1, True),
    "ppo.lam": (0, 1, False),
    "ppo.value_loss_coef": (0, float("inf"), False),
    "ppo.entropy_coef": (0, float("inf"), False),
    "ppo.learning_rate": (0, float("inf"), True),
    "ppo.desired_kl": (0, float("inf"), True),
    "ppo.max_grad_norm": (0, float("inf"), True),
    "model.gru_layers": (0, float("inf"), True),
    "model.gru_hidden_size": (0, float("inf"), True),
    "model.seq_len": (0, float("inf"), True),
    "model.init_noise_std": (0, float("inf"), True),
    "env.episode_length_s": (0, float("inf"), True),
    "env.action_clip": (0, float("inf"), True),
}


def validate(cfg: TrainConfig) -> TrainConfig:
    """`cfg` if every ranged setting is in range and the friction condition exists, else
    ConfigError naming the key, the value and the allowed range.
    """
    from terrain_manager.friction import normalize_condition

    for key, (low, high, low_open) in RANGES.items():
        group, name = key.split(".")
        check_range(key, getattr(getattr(cfg, group), name), low, high, low_open)
    if cfg.model.is_recurrent and cfg.runner.num_steps_per_env % cfg.model.seq_len:
        raise ConfigError(
            f"runner.num_steps_per_env={cfg.runner.num_steps_per_env}: expected a multiple of "
            f"model.seq_len={cfg.model.seq_len}"
        )
    r = cfg.runner
    if (r.clip_reward_at_zero or r.penalty_scale_start != 1.0) and cfg.env.only_positive_rewards:
        raise ConfigError(
            "env.only_positive_rewards=true: use runner.clip_reward_at_zero with penalty shaping"
        )
    if any(d <= 0 for d in cfg.model.mlp_dims):
        raise ConfigError(f"model.mlp_dims={list(cfg.model.mlp_dims)}: expected sizes > 0")
    try:
        normalize_condition(cfg.env.friction)
    except ValueError as exc:
        raise ConfigError(f"env.friction={cfg.env.friction!r}: {exc}") from exc
    return cfg


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """New dict: `override` merged into `base` recursively (inputs untouched)."""
    out = dict(base)
    for k, v in override.items():
        out[k] = (
            deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        )
    return out


def build_config(
    algo: str, config_file: str | None = None, overrides: dict[str, Any] | None = None
) -> TrainConfig:
    data = to_dict(TrainConfig(model=default_model(algo)))
    preset = CONFIG_DIR / f"{algo.replace('-', '_')}.yaml"
    for layer in (load_yaml(preset) if preset.exists() else {},
                  load_yaml(config_file) if config_file else {}, overrides or {}):  # fmt: skip
        data = deep_merge(data, layer)
    if data["model"]["algo"] != algo:
        raise ConfigError(f"config sets model.algo={data['model']['algo']} but --algo is {algo}")
    return validate(from_dict(TrainConfig, data))


def model_algo(algo: str) -> str:
    """PPO-Sensor is the PPO network on the 235-D observation (thesis §3.5)."""
    return "ppo" if algo == "ppo-sensor" else algo


def make_actuator(name: str, num_envs: int) -> Any:
    """None (ideal PD inside MuJoCo), the learned actuator net with its shipped weights, or
    the ground-truth series-elastic drive model (hardware mode, evaluation only).
    """
    if name == "ideal_pd":
        return None
    if name == "sea":
        from actuator_net.sea import SeaActuator

        return SeaActuator(num_envs)
    from actuator_net.net import LearnedActuator

    try:
        return LearnedActuator(num_envs)
    except (OSError, ValueError) as exc:
        raise SystemExit(
            f"--actuator learned: cannot load the actuator net weights: {exc}"
        ) from exc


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
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def _cli_overrides(a: argparse.Namespace) -> dict[str, Any]:
    runner: dict[str, Any] = {}
    for key, value in (("seed", a.seed), ("num_envs", a.num_envs), ("max_env_steps", a.steps),
                       ("max_minutes", a.max_minutes)):  # fmt: skip
        if value is not None:
            runner[key] = value
    out: dict[str, Any] = {"runner": runner} if runner else {}
    env: dict[str, Any] = {}
    if a.friction is not None:
        env["friction"] = a.friction
    if a.observation is not None:
        env["observation"] = a.observation
    if a.terrain is not None and a.terrain != "flat":
        env["terrain"] = {"kind": a.terrain}
    if a.algo == "ppo-sensor":
        env["height_scan"] = True
    if env:
        out["env"] = env
    return out


def main(argv: list[str] | None = None) -> Runner:
    a = parse_args(argv)
    # Limit BLAS/OpenMP threads before torch spins up its pool (shared 2-core machine).
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    resume_path = None
    if a.resume:
        resume_path = Path(a.resume)
        if resume_path.is_dir():
            resume_path = resume_path / "checkpoints" / "last.pt"
        data = load_checkpoint(resume_path)
        saved = data["train_config"]
        budget = {k: v for k, v in _cli_overrides(a).get("runner", {}).items()
                  if k in ("max_env_steps", "max_minutes")}  # fmt: skip
        cfg = validate(from_dict(TrainConfig, deep_merge(saved, {"runner": budget})))
        actuator_name = data["metadata"]["actuator"]
        out = Path(a.out) if a.out else resume_path.parent.parent
    else:
        cfg = build_config(model_algo(a.algo), a.config, _cli_overrides(a))
        actuator_name = a.actuator
        out = Path(a.out or f"runs/{a.algo}_{cfg.env.friction}_s{cfg.runner.seed}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
    runner = Runner(cfg, out, make_actuator(actuator_name, cfg.runner.num_envs), actuator_name)
    if resume_path is not None:
        runner.load(resume_path)
    runner.learn(max_iterations=a.iterations, progress=not a.no_progress)
    print(f"saved {out / 'checkpoints' / 'last.pt'} and export {out / 'policy'}")
    return runner


if __name__ == "__main__":
    run_cli(main, "train.py")
