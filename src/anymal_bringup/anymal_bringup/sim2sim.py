"""Sim-to-sim check: the slip-test scenario through the training env, without ROS.

Same policy, same command schedule, same friction changes (the terrain manager's resolved
list), no randomization, noise or pushes, and the same actuator model, so the return of the
ROS lockstep run and of `LocomotionEnv` should agree. Two details make the env follow the ROS
timeline: the env's schedule entries are moved half a policy step earlier (the env compares an
accumulated float clock with them; the sim uses the integer grid), and after a fall the env's
friction clock is put back to the run time (the env restarts a schedule per episode, the
slip test does not). The ideal PD runs as explicit torques in both (the ROS actuator node
computes them; MuJoCo's built-in PD would integrate the damping implicitly).

`python -m anymal_bringup.sim2sim BAG_DIR` compares a finished slip test (its summary.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from anymal_bringup.scenario import Scenario
from anymal_sim import constants, lockstep
from rl2_controller.observation import build_observation
from terrain_manager.timeline import to_schedule


def run_training_env(scenario: Scenario, policy_path: str, actuator: str) -> dict[str, object]:
    """Play `scenario` in LocomotionEnv (N = 1) with the exported policy; totals and traces."""
    from actuator_net.factory import make_actuator
    from rl2_controller.deployment import load_policy
    from training.task.locomotion_env import EnvConfig, LocomotionEnv, PushConfig
    from training.task.velocity_commands import CommandConfig

    torch.set_num_threads(1)
    policy = load_policy(policy_path)
    schedule = to_schedule(scenario.friction_changes(), shift_s=-0.5 * constants.POLICY_DT_S)
    cfg = EnvConfig(
        friction=schedule,
        episode_length_s=scenario.duration_s + 10.0,
        commands=CommandConfig(resampling_time_s=1e9),
        observation_noise=False,
        reset_randomization=None,
        push=PushConfig(enabled=False),
        nthread=0,
    )
    drive = make_actuator(actuator.removesuffix("_mujoco"), 1, explicit_pd=actuator == "ideal_pd")
    env = LocomotionEnv(cfg, 1, drive, seed=scenario.seed)
    env.reset()
    w = env.world
    total, errors, falls = 0.0, [], 0
    for i in range(scenario.policy_steps):
        env.commands.command[0] = scenario.command_at_ns(i * lockstep.POLICY_DT_NS)
        obs = build_observation(
            w.base_lin_vel_b, w.base_ang_vel_b, w.projected_gravity_b, env.commands.command,
            w.joint_pos_rad, w.joint_vel_rad_s, env.last_action,
            observation=policy.metadata["observation"],
        )  # fmt: skip
        action = np.asarray(policy.act(obs[0]), dtype=np.float64)
        _obs, _r, terminated, _trunc, info = env.step(action[None])
        total += float(info["thesis_reward"][0])
        errors.append(float(info["lin_vel_error_m_s"][0]))
        if terminated[0]:
            falls += 1
            t_run = (i + 1) * constants.POLICY_DT_S
            sampler = env.friction
            sampler.elapsed_s[0] = t_run
            sampler.static[:], sampler.dynamic[:] = schedule.at(np.array([t_run]))
            w.set_ground_friction([0], sampler.coefficient[0])
    return {
        "return": total,
        "mean_tracking_error_m_s": float(np.mean(errors)),
        "falls": falls,
        "final_base_pos_w": [float(v) for v in w.base_pos_w[0]],
    }


def compare_with_env(
    scenario: Scenario, policy_path: str, actuator: str, ros_summary: dict
) -> dict[str, object]:
    """Run the env on `scenario` and compare its return with a ROS slip-test summary."""
    env = run_training_env(scenario, policy_path, actuator)
    ros = float(ros_summary["return"])
    gap = abs(ros - env["return"]) / max(abs(env["return"]), 1e-9) * 100.0
    extra = {}
    if actuator == "ideal_pd":  # also against the PD exactly as training ran it
        implicit = run_training_env(scenario, policy_path, "ideal_pd_mujoco")
        extra = {
            "env_return_mujoco_pd": implicit["return"],
            "gap_pct_vs_mujoco_pd": abs(ros - implicit["return"])
            / max(abs(implicit["return"]), 1e-9)
            * 100.0,
            "env_falls_mujoco_pd": implicit["falls"],
        }
    return {
        **extra,
        "ros_return": ros,
        "env_return": env["return"],
        "gap_pct": gap,
        "within_2pct": gap <= 2.0,
        "ros_tracking_error_m_s": ros_summary.get("mean_tracking_error_m_s"),
        "env_tracking_error_m_s": env["mean_tracking_error_m_s"],
        "ros_falls": ros_summary.get("falls"),
        "env_falls": env["falls"],
        "ros_final_base_pos_w": ros_summary.get("final_base_pos_w"),
        "env_final_base_pos_w": env["final_base_pos_w"],
        "actuator": actuator,
    }


def main(argv: list[str] | None = None) -> int:
    """CLI: compare a finished slip test (bags/<run>) with the training env."""
    ap = argparse.ArgumentParser(prog="python -m anymal_bringup.sim2sim")
    ap.add_argument("run_dir", type=Path, help="slip-test output dir (with summary.json)")
    ap.add_argument("--policy", default="")
    ap.add_argument("--actuator", default="ideal_pd")
    ap.add_argument("--scenario", type=Path, help="scenario YAML used by the run")
    ap.add_argument("--duration", type=float)
    ap.add_argument("--friction")
    ap.add_argument("--seed", type=int)
    a = ap.parse_args(argv)
    result = json.loads((a.run_dir / "summary.json").read_text())
    scenario = Scenario.from_yaml(a.scenario) if a.scenario else Scenario()
    scenario = scenario.with_overrides(duration_s=a.duration, friction=a.friction, seed=a.seed)
    if "summary" not in result:
        print("no summary in that run", file=sys.stderr)
        return 1
    out = compare_with_env(scenario, a.policy, a.actuator, result["summary"])
    print(json.dumps(out))
    return 0 if out["within_2pct"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
