"""What a training run writes while it learns: progress.csv, TensorBoard, episode statistics.

progress.csv has a fixed schema (LOG_FIELDS, then the per-term rewards), so an iteration without
finished episodes still writes every column and a resumed run appends to the same columns.
"""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

LOG_FIELDS = (
    "iteration", "env_steps", "wall_s", "steps_per_s", "collect_s", "update_s",
    "episode_return", "episode_length_s", "fall_rate", "episodes", "lin_vel_error_m_s",
    "ang_vel_error_rad_s", "train_reward_per_step", "value_loss", "surrogate_loss",
    "entropy", "kl", "learning_rate", "action_std", "command_scale", "penalty_scale",
    "estimator_loss", "estimator_mu_abs_err", "estimator_vel_abs_err",
)  # fmt: skip


class ProgressLog:
    """Append one row per iteration to `<out>/progress.csv` and, if installed, TensorBoard.

    Args:
        out: run directory.
        reward_terms: names of the reward terms (logged as `term/<name>` columns).

    """

    def __init__(self, out: Path, reward_terms: list[str]) -> None:
        self.path = out / "progress.csv"
        self.out = out
        self.fields = [
            *LOG_FIELDS,
            "episode_lin_vel_error_m_s",
            *(f"term/{k}" for k in reward_terms),
        ]
        self._writer: Any = None

    def write(self, row: dict[str, float], env_steps: int) -> None:
        """Append `row` (missing columns empty) and its finite scalars to TensorBoard."""
        fields, new = self.fields, not self.path.exists()
        if not new:  # a resumed run keeps the columns its file was started with
            with self.path.open(newline="") as f:
                fields = next(csv.reader(f), fields)
        with self.path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: row.get(k, "") for k in fields})
        writer = self._tb()
        if writer is not None:
            for k, v in row.items():
                if k != "iteration" and isinstance(v, (int, float)) and np.isfinite(v):
                    writer.add_scalar(_tb_name(k), v, env_steps)

    def close(self) -> None:
        if self._writer:
            self._writer.close()

    def _tb(self):  # noqa: ANN202 - optional dependency
        if self._writer is None:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self._writer = SummaryWriter(str(self.out / "tb"))
            except ImportError:
                self._writer = False
        return self._writer or None


class EpisodeAccumulator:
    """Per-iteration statistics of finished episodes and of every step."""

    def __init__(self) -> None:
        self.returns: list[np.ndarray] = []
        self.lengths: list[np.ndarray] = []
        self.fell: list[np.ndarray] = []
        self.ep_err: list[np.ndarray] = []
        self.terms: dict[str, list[np.ndarray]] = {}
        self.step_reward = self.lin_err = self.ang_err = 0.0
        self.n_steps = 0

    def add_step(self, reward: np.ndarray, info: dict) -> None:
        self.step_reward += float(reward.mean())
        self.lin_err += float(info["lin_vel_error_m_s"].mean())
        self.ang_err += float(info["ang_vel_error_rad_s"].mean())
        self.n_steps += 1
        ep = info.get("episode")
        if ep is not None:
            self.returns.append(ep["return"])
            self.lengths.append(ep["length_steps"])
            self.fell.append(ep["fell"])
            self.ep_err.append(ep["lin_vel_error_m_s"])
            for k, v in ep["terms"].items():
                self.terms.setdefault(k, []).append(v)

    def summary(self, previous: dict[str, float]) -> dict[str, float]:
        from anymal_sim.constants import POLICY_DT_S

        n = max(self.n_steps, 1)
        out = {
            "train_reward_per_step": self.step_reward / n,
            "lin_vel_error_m_s": self.lin_err / n,
            "ang_vel_error_rad_s": self.ang_err / n,
        }
        if not self.returns:  # no episode ended: repeat the last episode stats
            keep = {k: v for k, v in previous.items() if k not in out}
            return {**keep, **out, "episodes": 0}
        lengths = np.concatenate(self.lengths)
        out.update(
            episode_return=float(np.concatenate(self.returns).mean()),
            episode_length_s=float(lengths.mean() * POLICY_DT_S),
            fall_rate=float(np.concatenate(self.fell).mean()),
            episodes=int(lengths.size),
            episode_lin_vel_error_m_s=float(np.concatenate(self.ep_err).mean()),
        )
        for k, v in self.terms.items():
            out[f"term/{k}"] = float(np.concatenate(v).mean())
        return out


class OtherProcessesLoad:
    """CPU cores that other processes used since the previous call (Linux /proc/stat).

    Why not the load average: it counts this run's own MuJoCo threads, which keep it near the
    core count during every rollout, so the update would never get its second thread.
    """

    def __init__(self) -> None:
        self._last = self._sample()

    @staticmethod
    def _sample() -> tuple[float, float, float] | None:
        """(wall s, busy CPU s of the whole machine, CPU s of this process) or None."""
        try:
            with open("/proc/stat") as f:
                ticks = [int(x) for x in f.readline().split()[1:9]]
        except (OSError, ValueError):
            return None
        # user nice system idle iowait irq softirq steal: busy = all but idle and iowait
        busy_s = (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")
        own = os.times()
        return time.monotonic(), busy_s, own.user + own.system

    def cores(self) -> float | None:
        now = self._sample()
        last, self._last = self._last, now
        if now is None or last is None or now[0] <= last[0]:
            return None
        return max(0.0, ((now[1] - last[1]) - (now[2] - last[2])) / (now[0] - last[0]))


def truncate_progress(path: Path, last_iteration: int) -> int:
    """Drop the rows of progress.csv logged after `last_iteration`; return how many.

    Why: a run killed (kill -9, power loss) after logging iteration k but before checkpointing
    it resumes from an earlier checkpoint and logs k again, so the curve would hold the same
    iteration twice (rows 1, 2, 3, 4, 4, 5) with two different values. The checkpoint is the
    truth: the rows after it describe training that was lost. Rewritten atomically.
    """
    if not path.is_file():
        return 0
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return 0
    col = rows[0].index("iteration") if "iteration" in rows[0] else 0
    keep = [rows[0]]
    for row in rows[1:]:
        try:
            if int(float(row[col])) <= last_iteration:
                keep.append(row)
        except (ValueError, IndexError):  # a torn last line of the killed process
            pass
    dropped = len(rows) - len(keep)
    if dropped:
        tmp = path.with_name(f".{path.name}.tmp")
        with tmp.open("w", newline="") as f:
            csv.writer(f).writerows(keep)
        os.replace(tmp, path)
    return dropped


def _tb_name(key: str) -> str:
    if key.startswith("term/"):
        return "reward/" + key[5:]
    if key.startswith("estimator_"):
        return "estimator/" + key[len("estimator_") :]
    group = "loss" if key in ("value_loss", "surrogate_loss", "entropy", "kl") else "train"
    return f"{group}/{key}"
