"""Log (target, q, q_dot, tau) at 200 Hz from robots driven by the ground-truth ANYdrive model.

    python -m actuator_net.generate_data [--config PATH] [--seed N] [--out-dir DIR]

Writes DIR/{train,val,test}.npz (gitignored; regenerate them with this command). Each split runs
every excitation family on fresh episodes from its own seed stream; the test split also runs the
test-only families. One env is one episode of `episode_s`; a ground robot that falls is reset
and its log marks the start of a new segment there. Prints one JSON line of statistics.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from actuator_net.config import SPLITS, GenerateConfig, load_config
from actuator_net.excitation import FAMILIES
from actuator_net.rigs import FixedBaseRig, GroundRig
from actuator_net.sea import SeaActuator, SeaParams
from anymal_sim import constants

LOG_FIELDS: tuple[str, ...] = ("target_rad", "q_rad", "qd_rad_s", "tau_nm")


def rollout(rig: FixedBaseRig | GroundRig, actuator: SeaActuator, targets: np.ndarray) -> dict:
    """Drive `rig` with `targets` (T, N, 12) through `actuator`; log every physics step.

    Row k holds the target, the joint state read before step k, and the torque applied
    during step k; `segment_start[k]` marks the first row after a (re)set of that env.
    """
    num_steps, n = targets.shape[:2]
    log = {k: np.empty((num_steps, n, constants.NUM_JOINTS), dtype=np.float32) for k in LOG_FIELDS}
    segment_start = np.zeros((num_steps, n), dtype=bool)
    segment_start[0] = True
    all_ids = np.arange(n)
    rig.reset(all_ids)
    actuator.reset(all_ids)
    for k in range(num_steps):
        q, qd = rig.joint_pos_rad, rig.joint_vel_rad_s
        tau = actuator.torques(targets[k], q, qd)
        log["target_rad"][k], log["q_rad"][k], log["qd_rad_s"][k], log["tau_nm"][k] = (
            targets[k],
            q,
            qd,
            tau,
        )
        rig.step(tau)
        fallen = np.nonzero(rig.fallen())[0]
        if fallen.size and k + 1 < num_steps:
            rig.reset(fallen)
            actuator.reset(fallen)
            segment_start[k + 1, fallen] = True
    log["segment_start"] = segment_start
    return log


def generate_split(split: str, cfg: GenerateConfig, seed: int, params: SeaParams) -> dict:
    """All families of one split, concatenated along the env axis (same length T)."""
    num_steps = round(cfg.episode_s / constants.PHYSICS_DT_S)
    n = cfg.envs_per_family(split)
    names = [k for k, f in FAMILIES.items() if f.in_training or split == "test"]
    seeds = np.random.SeedSequence([seed, SPLITS.index(split)]).spawn(len(FAMILIES))
    rigs = {"air": FixedBaseRig(n, nthread=cfg.nthread), "ground": GroundRig(n, cfg.nthread)}
    parts, family_of_env = [], []
    for name in names:
        family = FAMILIES[name]
        rng = np.random.default_rng(seeds[list(FAMILIES).index(name)])
        targets = family.make_targets(rng, n, num_steps)
        parts.append(rollout(rigs[family.rig], SeaActuator(n, params), targets))
        family_of_env += [name] * n
    out = {k: np.concatenate([p[k] for p in parts], axis=1) for k in parts[0]}
    out["family"] = np.array(family_of_env)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default=None, help="YAML (default: package config)")
    parser.add_argument("--seed", type=int, default=None, help="overrides generate.seed")
    parser.add_argument("--out-dir", default=None, help="overrides generate.out_dir")
    args = parser.parse_args(argv)
    cfg = load_config(args.config).generate
    seed = cfg.seed if args.seed is None else args.seed
    out_dir = Path(args.out_dir or cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    params = SeaParams()
    stats: dict = {"seed": seed, "out_dir": str(out_dir), "splits": {}}
    t0 = time.perf_counter()
    for split in SPLITS:
        data = generate_split(split, cfg, seed, params)
        meta = {
            "seed": seed,
            "split": split,
            "generate": dataclasses.asdict(cfg),
            "sea_params": dataclasses.asdict(params),
        }
        data["meta_json"] = np.array(json.dumps(meta))
        np.savez_compressed(out_dir / f"{split}.npz", **data)
        tau = data["tau_nm"]
        stats["splits"][split] = {
            "episodes": int(tau.shape[1]),
            "samples": int(tau.size),
            "families": sorted(set(data["family"].tolist())),
            "resets": int(data["segment_start"][1:].sum()),
            "tau_abs_max_nm": round(float(np.abs(tau).max()), 2),
            "tau_rms_nm": round(float(np.sqrt(np.mean(tau.astype(np.float64) ** 2))), 3),
            "saturated_fraction": round(float(np.mean(np.abs(tau) >= params.torque_limit_nm)), 4),
        }
    stats["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(stats))


if __name__ == "__main__":
    main()
