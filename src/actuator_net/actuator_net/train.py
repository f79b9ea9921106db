"""Fit the actuator MLP to the ground-truth logs and write the shipped weights file.

    python -m actuator_net.train [--config PATH] [--data-dir DIR] [--out PATH]
                                 [--taps 0 1 2] [--hidden 32 32] [--activation softsign]

Reads the train and val splits (DIR/train.npz, DIR/val.npz from `python -m
actuator_net.generate_data`, plus DIR/train_*.npz, DIR/val_*.npz if present), keeps the
epoch with the lowest validation RMSE, and prints one JSON line. The test split is not read here.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from actuator_net.config import DEFAULT_WEIGHTS, TrainConfig, load_config
from actuator_net.dataset import Episodes, history_features, torque_metrics
from actuator_net.net import MlpNet, save_weights


def _samples(
    data_dir: Path, split: str, taps: tuple[int, ...]
) -> tuple[torch.Tensor, torch.Tensor, list[str]]:
    """(features, torques, excitation families) of one split."""
    ep = Episodes.load_split(data_dir, split)
    x = history_features(ep, taps)
    families = sorted(set(ep.family.tolist()))
    return (torch.from_numpy(x.reshape(-1, x.shape[-1])), torch.from_numpy(ep.tau_nm.reshape(-1)),
            families)  # fmt: skip


def predict(net: MlpNet, x: torch.Tensor, chunk: int = 1 << 18) -> torch.Tensor:
    """Unclipped net torques for many samples, in chunks to bound memory."""
    with torch.inference_mode():
        return torch.cat([net(x[i : i + chunk]) for i in range(0, x.shape[0], chunk)])


def fit(
    cfg: TrainConfig,
    x_train: torch.Tensor,
    y_train: torch.Tensor,
    x_val: torch.Tensor,
    y_val: torch.Tensor,
) -> tuple[MlpNet, dict]:
    """Adam on MSE of the standardized torque, cosine learning-rate decay, best-on-val."""
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    net = MlpNet(x_train.shape[1], cfg.hidden, cfg.activation, cfg.linear_skip)
    net.input_mean.copy_(x_train.mean(0))
    net.input_std.copy_(x_train.std(0).clamp_min(1e-6))
    net.output_scale.copy_(y_train.std())
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    steps_per_epoch = max(1, cfg.samples_per_epoch // cfg.batch_size)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.epochs * steps_per_epoch)
    best_rmse, best_state, history = float("inf"), None, []
    for _ in range(cfg.epochs):
        net.train()
        idx = torch.randint(0, x_train.shape[0], (steps_per_epoch, cfg.batch_size), generator=gen)
        for batch in idx:
            loss = torch.mean(((net(x_train[batch]) - y_train[batch]) / net.output_scale) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
        net.eval()
        val_rmse = torque_metrics(predict(net, x_val).clamp(-80, 80).numpy(), y_val.numpy())
        history.append(round(val_rmse["rmse_nm"], 4))
        print(f"epoch {len(history)}/{cfg.epochs}: val RMSE {history[-1]} N m", file=sys.stderr)
        if val_rmse["rmse_nm"] < best_rmse:
            best_rmse = val_rmse["rmse_nm"]
            best_state = {k: v.clone() for k, v in net.state_dict().items()}
    net.load_state_dict(best_state)
    return net.eval(), {"val_rmse_nm": best_rmse, "val_rmse_per_epoch": history}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default=None, help="YAML (default: package config)")
    parser.add_argument("--data-dir", default=None, help="overrides generate.out_dir")
    parser.add_argument("--out", default=str(DEFAULT_WEIGHTS), help="weights file to write")
    parser.add_argument("--taps", type=int, nargs="+", default=None)
    parser.add_argument("--hidden", type=int, nargs="+", default=None)
    parser.add_argument("--activation", default=None)
    parser.add_argument("--epochs", type=int, default=None)
    parser.add_argument("--linear-skip", type=int, choices=(0, 1), default=None)
    args = parser.parse_args(argv)
    full = load_config(args.config)
    overrides = {
        k: v
        for k in ("taps", "hidden", "activation", "epochs", "linear_skip")
        if (v := getattr(args, k)) is not None
    }
    if "linear_skip" in overrides:
        overrides["linear_skip"] = bool(overrides["linear_skip"])
    cfg = dataclasses.replace(
        full.train, **{k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    )
    torch.set_num_threads(cfg.threads)
    data_dir = Path(args.data_dir or full.generate.out_dir)
    t0 = time.perf_counter()
    x_train, y_train, train_families = _samples(data_dir, "train", cfg.taps)
    x_val, y_val, _ = _samples(data_dir, "val", cfg.taps)
    net, report = fit(cfg, x_train, y_train, x_val, y_val)
    with np.load(data_dir / "train.npz", allow_pickle=False) as f:
        data_meta = json.loads(str(f["meta_json"])) if "meta_json" in f.files else {}
    data_meta["extra_files"] = sorted(p.name for p in data_dir.glob("train_*.npz"))
    data_meta["train_families"] = train_families
    meta = {
        "model": "mlp",
        "hidden": list(cfg.hidden),
        "linear_skip": cfg.linear_skip,
        "train_config": {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(cfg).items()
        },
        "data": data_meta,
        "train_samples": int(y_train.numel()),
        "val_rmse_nm": round(report["val_rmse_nm"], 4),
        "num_params": int(sum(p.numel() for p in net.parameters())),
    }
    save_weights(args.out, net, cfg.taps, meta)
    report.update(
        out=args.out,
        num_params=meta["num_params"],
        taps=list(cfg.taps),
        hidden=list(cfg.hidden),
        activation=cfg.activation,
        linear_skip=cfg.linear_skip,
        wall_s=round(time.perf_counter() - t0, 1),
    )
    print(json.dumps(report))


if __name__ == "__main__":
    main()
