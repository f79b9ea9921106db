"""Does the policy's memory know the ground friction? A probe of the GRU state (RL²'s mechanism).

RL²'s argument is that the recurrent state identifies the unknown ground from proprioception,
so the policy can act on it. This rolls an exported policy out on the task env under RI
friction (a new μ every 5–10 s and at every reset) and records, at every control step, what the
policy holds and the coefficient μ of the ground under the robot. A probe is then fitted on half
of the robots and scored on the other half:

  observation         the current 48-D observation: what a memoryless policy has;
  GRU state           the recurrent state after that observation (recurrent policies only);
  GRU state + obs.    both, which is what the Concat policy's MLP reads.

A policy trained with the ground estimator (v2) also gets the estimator's own μ̂ scored
directly (no probe fitted: "estimator"), and the median time it takes to identify a friction
change (|μ̂ − μ| < 0.1 held for 0.5 s, `anymal_bringup.adaptation`).

If the GRU state predicts μ much better than the observation, the memory has identified the
ground; the error binned by time since the last friction change says how fast. Two probes:
ridge regression (what a linear read-out finds) and a small MLP (what any read-out finds).

    python training/memory_probe.py policies/ppo_rnn_concat_rr policies/ppo_rr \
        --out docs/results/memory_probe
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from actuator_net.factory import make_actuator
from anymal_bringup.adaptation import MU_HOLD_S, MU_TOLERANCE, time_until_held_below
from anymal_sim import constants
from terrain_manager.friction import DEFAULT_RI_INTERVAL_S
from training.evaluation.policy_source import load_policy
from training.rl.config import ConfigError, positive_float, positive_int, run_cli
from training.task.locomotion_env import EnvConfig, LocomotionEnv

PROBE_SEED = 20_000
# Time walked on the current ground (s): 0 = a change or reset has just happened.
SINCE_CHANGE_BINS_S = (0.0, 0.1, 0.5, 1.0, 2.0, 5.0, np.inf)
# A fixed window of past observations (every 2nd control step over 0.48 s, 13 frames): what a
# policy with a plain history buffer, and no learned memory, could know.
HISTORY_FRAMES, HISTORY_STRIDE = 13, 2
FEATURE_SETS = ("observation", "observation_history", "gru_state", "gru_state+observation")
MEMORYLESS_SETS = FEATURE_SETS[:2]


def rollout(
    policy_dir: Path,
    num_envs: int,
    duration_s: float,
    seed: int = PROBE_SEED,
    stride: int = 2,
    ri_interval_s: tuple[float, float] = DEFAULT_RI_INTERVAL_S,
) -> dict[str, Any]:
    """Observations, GRU states, ground μ and time on that ground, every `stride` control steps.

    The GRU state is recorded after the policy has read the observation, and μ is the ground the
    robot stands on at that moment; the state is carried across episodes if the policy was
    trained that way, as in the evaluation.
    """
    if num_envs < 2:
        raise ConfigError("the probe needs at least 2 robots (one half fits, the other scores)")
    if duration_s <= 0 or stride < 1:
        raise ConfigError(f"duration_s must be > 0 and stride >= 1, got {duration_s}, {stride}")
    source = load_policy(policy_dir)  # a policy directory, export, run directory or checkpoint
    meta = source.metadata
    actor = source.actor(num_envs)
    gru = meta["gru"]
    estimator = "mu" in (meta.get("estimator") or {}).get("outputs", [])
    env = LocomotionEnv(
        EnvConfig(
            friction="RI",
            friction_ri_interval_s=ri_interval_s,
            observation=meta.get("observation", "with_lin_vel"),
        ),
        num_envs,
        make_actuator(source.actuator, num_envs, error=SystemExit),
        seed=seed,
    )
    obs = env.reset()
    since_change_s = np.zeros(num_envs)
    rec: dict[str, list] = {"obs": [], "history": [], "gru": [], "mu": [], "since_change_s": []}
    if estimator:
        rec["estimate"] = []
    mu_index = meta["estimator"]["outputs"].index("mu") if estimator else 0
    window = (HISTORY_FRAMES - 1) * HISTORY_STRIDE + 1
    past = [obs.copy()] * window  # the newest last; the trial's first frame stands in before t = 0
    steps = int(round(duration_s / constants.POLICY_DT_S))
    for k in range(steps):
        action = actor.act(obs)
        if k % stride == 0:
            if estimator:
                rec["estimate"].append(actor.last_estimate[:, mu_index].astype(np.float64))
            h_next = actor.hidden if gru else torch.zeros(1, num_envs, 1)
            rec["obs"].append(obs.copy())
            rec["history"].append(np.concatenate(past[::-HISTORY_STRIDE], axis=1))
            rec["gru"].append(h_next.permute(1, 0, 2).reshape(num_envs, -1).numpy().copy())
            rec["mu"].append(env.friction.coefficient.copy())
            rec["since_change_s"].append(since_change_s.copy())
        mu_before = env.friction.coefficient.copy()
        obs, _, term, trunc, _ = env.step(action.astype(np.float64))
        ended = term | trunc
        past = [*past[1:], obs.copy()]
        if not meta["rl2_carry_hidden"]:
            actor.reset(ended)
        changed = ended | (env.friction.coefficient != mu_before)
        since_change_s = np.where(changed, 0.0, since_change_s + constants.POLICY_DT_S)
    return {
        "policy": str(policy_dir),
        "algo": meta["algo"],
        "seed": meta.get("seed"),
        "train_friction": meta["train_friction"],
        "recurrent": gru is not None,
        "sample_dt_s": stride * constants.POLICY_DT_S,
        **{k: np.stack(v, axis=1) for k, v in rec.items()},  # (envs, samples, ...)
    }


def _standardize(train: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, std = train.mean(0), train.std(0)
    std = np.where(std > 1e-8, std, 1.0)  # constant features (a dead unit) carry nothing
    return (train - mean) / std, (test - mean) / std


def ridge_probe(
    x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, l2: float = 1e-2
) -> np.ndarray:
    """Predictions of a ridge regression (standardized features, intercept not penalized)."""
    xs, xt = _standardize(x_train, x_test)
    xs = np.hstack([xs, np.ones((len(xs), 1))])
    xt = np.hstack([xt, np.ones((len(xt), 1))])
    reg = l2 * len(xs) * np.eye(xs.shape[1])
    reg[-1, -1] = 0.0
    w = np.linalg.solve(xs.T @ xs + reg, xs.T @ y_train)
    return xt @ w


def mlp_probe(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_test: np.ndarray,
    hidden: int = 64,
    iterations: int = 2000,
    seed: int = 0,
) -> np.ndarray:
    """Predictions of a 2-layer MLP regressor (Adam, mini-batches of 512)."""
    xs, xt = _standardize(x_train, x_test)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    net = torch.nn.Sequential(
        torch.nn.Linear(xs.shape[1], hidden),
        torch.nn.ELU(),
        torch.nn.Linear(hidden, hidden),
        torch.nn.ELU(),
        torch.nn.Linear(hidden, 1),
    )
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    x = torch.from_numpy(xs).float()
    y = torch.from_numpy(y_train).float().unsqueeze(1)
    for _ in range(iterations):
        idx = torch.randint(0, len(x), (min(512, len(x)),), generator=gen)
        loss = torch.nn.functional.mse_loss(net(x[idx]), y[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return net(torch.from_numpy(xt).float()).squeeze(1).numpy().astype(np.float64)


def r_squared(y: np.ndarray, pred: np.ndarray) -> float:
    """1 - SSE/SST: 1 is a perfect read-out, 0 is no better than the mean μ."""
    sst = float(((y - y.mean()) ** 2).sum())
    return 1.0 - float(((y - pred) ** 2).sum()) / sst if sst > 0 else float("nan")


def features(data: dict[str, Any], name: str) -> np.ndarray:
    """(envs, samples, D) feature array of one feature set."""
    if name == "observation":
        return data["obs"]
    if name == "observation_history":
        return data["history"]
    if not data["recurrent"]:
        raise ConfigError(f"{data['policy']} has no GRU; feature set {name!r} needs one")
    if name == "gru_state":
        return data["gru"]
    if name == "gru_state+observation":
        return np.concatenate([data["gru"], data["obs"]], axis=2)
    raise ValueError(f"unknown feature set {name!r}; expected one of {FEATURE_SETS}")


def probe(data: dict[str, Any], mlp_iterations: int = 2000) -> dict[str, Any]:
    """R² and mean |error| of μ per feature set and probe, on the held-out robots (odd ids)."""
    mu, since = data["mu"], data["since_change_s"]
    train, test = slice(0, None, 2), slice(1, None, 2)
    y_train, y_test = mu[train].reshape(-1), mu[test].reshape(-1)
    since_test = since[test].reshape(-1)
    bins = np.digitize(since_test, SINCE_CHANGE_BINS_S[1:-1])
    out: dict[str, Any] = {
        "policy": data["policy"],
        "algo": data["algo"],
        "seed": data.get("seed"),
        "train_friction": data["train_friction"],
        "samples": {"fit": int(y_train.size), "score": int(y_test.size)},
        "since_change_bins_s": [  # [from, to) in s; None = open-ended (strict JSON has no inf)
            [a, b if np.isfinite(b) else None]
            for a, b in zip(SINCE_CHANGE_BINS_S[:-1], SINCE_CHANGE_BINS_S[1:])
        ],
        "samples_per_bin": [int((bins == b).sum()) for b in range(len(SINCE_CHANGE_BINS_S) - 1)],
        "mean_mu_abs_error": _binned_abs_error(y_test, np.full_like(y_test, y_train.mean()), bins),
        "probes": {},
    }
    sets = FEATURE_SETS if data["recurrent"] else MEMORYLESS_SETS
    for name in sets:
        x = features(data, name)
        d = x.shape[2]
        x_train, x_test = x[train].reshape(-1, d), x[test].reshape(-1, d)
        predictions = {
            "ridge": ridge_probe(x_train, y_train, x_test),
            "mlp": mlp_probe(x_train, y_train, x_test, iterations=mlp_iterations),
        }
        for kind, pred in predictions.items():
            out["probes"][f"{name}/{kind}"] = {
                "r2": round(r_squared(y_test, pred), 4),
                "abs_error": round(float(np.abs(pred - y_test).mean()), 4),
                "abs_error_by_since_change": _binned_abs_error(y_test, pred, bins),
            }
    if "estimate" in data:
        pred = data["estimate"][test].reshape(-1)
        out["probes"]["estimator/direct"] = {
            "r2": round(r_squared(y_test, pred), 4),
            "abs_error": round(float(np.abs(pred - y_test).mean()), 4),
            "abs_error_by_since_change": _binned_abs_error(y_test, pred, bins),
        }
        times = identification_times_s(data)
        out["identification"] = {
            "changes": len(times),
            "identified": sum(t is not None for t in times),
            "median_s": None if not any(t is not None for t in times)
            else round(float(np.median([t for t in times if t is not None])), 3),
        }  # fmt: skip
    return out


def identification_times_s(data: dict[str, Any]) -> list[float | None]:
    """Per friction change (or reset) of every robot: time until |μ̂ − μ| < 0.1 holds 0.5 s."""
    dt = data["sample_dt_s"]
    out: list[float | None] = []
    for mu, since, est in zip(data["mu"], data["since_change_s"], data["estimate"]):
        t = np.arange(mu.size) * dt
        starts = np.nonzero(since == 0.0)[0]
        starts = starts[starts > 0]  # the trial's start is not a change
        for i, k in enumerate(starts):
            stop = t[starts[i + 1]] if i + 1 < len(starts) else t[-1] + dt
            err = np.abs(est - mu[k])
            out.append(time_until_held_below(t, err, t[k], stop, MU_TOLERANCE, MU_HOLD_S))
    return out


def _binned_abs_error(y: np.ndarray, pred: np.ndarray, bins: np.ndarray) -> list[float | None]:
    err = np.abs(pred - y)
    return [
        round(float(err[bins == b].mean()), 4) if (bins == b).any() else None
        for b in range(len(SINCE_CHANGE_BINS_S) - 1)
    ]


def policy_label(result: dict[str, Any]) -> str:
    """'ppo-rnn-concat s0 (ppo_rnn_concat_rr)': algorithm, training seed and directory."""
    path = Path(result["policy"])
    name = path.parent.name if path.name == "policy" else path.name  # runs/<run>/policy
    seed = result.get("seed")
    return (
        f"{result['algo']} s{seed} ({name})" if seed is not None else f"{result['algo']} ({name})"
    )


def table(results: list[dict[str, Any]]) -> str:
    """Markdown: a summary (R² of every feature set, MLP and ridge probe), then per probe the
    mean |μ error| binned by time since the last friction change.
    """
    summary = [
        "| policy | " + " | ".join(FEATURE_SETS) + " | estimator μ̂ | identified in |",
        "|---|" + "---|" * (len(FEATURE_SETS) + 2),
    ]
    for r in results:
        cells = []
        for f in FEATURE_SETS:
            mlp, ridge = r["probes"].get(f"{f}/mlp"), r["probes"].get(f"{f}/ridge")
            cells.append("–" if mlp is None else f"{mlp['r2']:.2f} ({ridge['r2']:.2f})")
        est, ident = r["probes"].get("estimator/direct"), r.get("identification")
        cells.append("–" if est is None else f"{est['r2']:.2f}")
        if ident is None:
            cells.append("–")
        else:
            median = "not identified" if ident["median_s"] is None else f"{ident['median_s']} s"
            cells.append(f"{median} ({ident['identified']}/{ident['changes']})")
        summary.append(f"| {policy_label(r)} | " + " | ".join(cells) + " |")
    edges = SINCE_CHANGE_BINS_S
    heads = [
        f"{a:g}–{b:g} s" if np.isfinite(b) else f"≥ {a:g} s" for a, b in zip(edges[:-1], edges[1:])
    ]
    lines = [
        "R² of μ on the held-out robots, MLP probe (ridge probe in brackets):",
        "",
        *summary,
        "",
        "Mean |μ error| by time on the current ground (since the last friction change or reset):",
        "",
        "| policy | features / probe | R² | " + " | ".join(f"{h}" for h in heads) + " |",
        "|---|---|---|" + "---|" * len(heads),
    ]
    for r in results:
        name = policy_label(r)
        base = " | ".join(_fmt(v) for v in r["mean_mu_abs_error"])
        lines.append(f"| {name} | mean μ (no probe) | 0 | {base} |")
        for key, p in r["probes"].items():
            errs = " | ".join(_fmt(v) for v in p["abs_error_by_since_change"])
            lines.append(f"| {name} | {key} | {p['r2']:.2f} | {errs} |")
    counts = results[0]["samples_per_bin"] if results else []
    lines.append("")
    lines.append(
        "Held-out samples per bin: " + ", ".join(f"{h}: {c}" for h, c in zip(heads, counts)) + "."
    )
    return "\n".join(lines) + "\n"


def _fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.3f}"


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "policies", nargs="+", type=Path,
        help="policy directories, exported policy.pt files, run directories or checkpoints",
    )  # fmt: skip
    p.add_argument("--num-envs", type=positive_int, default=128)
    p.add_argument("--seconds", type=positive_float, default=40.0, help="sim time per robot")
    p.add_argument("--stride", type=positive_int, default=2, help="record every N-th control step")
    p.add_argument("--mlp-iterations", type=positive_int, default=2000)
    p.add_argument("--seed", type=int, default=PROBE_SEED)
    p.add_argument("--out", type=Path, default=None, help="write probe.json and table.md here")
    a = p.parse_args(argv)
    results = []
    for pol in a.policies:
        data = rollout(pol, a.num_envs, a.seconds, a.seed, a.stride)
        results.append(probe(data, a.mlp_iterations))
        print(
            f"{pol}: "
            + ", ".join(f"{k} R² {v['r2']:.2f}" for k, v in results[-1]["probes"].items()),
            flush=True,
        )
    md = table(results)
    print(md)
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / "probe.json").write_text(
            json.dumps(
                {
                    "command": "python training/memory_probe.py "
                    + " ".join(sys.argv[1:] if argv is None else argv),
                    "num_envs": a.num_envs,
                    "seconds": a.seconds,
                    "stride": a.stride,
                    "seed": a.seed,
                    "results": results,
                },
                indent=1,
            )
        )
        (a.out / "table.md").write_text(md)
    return results


if __name__ == "__main__":
    run_cli(main, "memory_probe.py")
