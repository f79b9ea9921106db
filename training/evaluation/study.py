"""The command line of the evaluation studies that cache their per-episode results."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from training.evaluation.policy_source import policy_file
from training.evaluation.rollout import EVAL_SEED, RUNS_HELP
from training.rl.config import positive_int


def add_study_args(p: argparse.ArgumentParser, default_out: Path) -> None:
    """Arguments of the evaluation studies that cache per-episode results in <out>."""
    p.add_argument("runs", nargs="*", type=Path, help=RUNS_HELP)
    p.add_argument("--envs", type=positive_int, default=128, help="robots per run and condition")
    p.add_argument("--seed", type=int, default=EVAL_SEED, help="evaluation seed (fixed)")
    p.add_argument("--out", type=Path, default=default_out)
    p.add_argument("--tables", action="store_true", help="only rebuild outputs from the cache")


def run_or_load_study(
    p: argparse.ArgumentParser,
    a: argparse.Namespace,
    run: Callable[[Path], list[dict[str, Any]]],
    load: Callable[[list], list[dict[str, Any]]] = list,
) -> list[dict[str, Any]]:
    """`run(cache)` for the given runs, or with --tables `load` the cache <out>/per_episode.json.

    Bad arguments and a cache made with other settings (`run` raises ValueError) are CLI errors.
    """
    if not a.runs and not a.tables:
        p.error("give run directories, or --tables to rebuild from the cache")
    missing = [str(r) for r in a.runs if policy_file(r) is None]
    if missing:
        p.error(f"no checkpoint or exported policy for {missing}")
    torch.set_num_threads(1)
    cache = a.out / "per_episode.json"
    if a.tables:
        if not cache.exists():
            p.error(f"{cache} does not exist: run the evaluation first")
        return load(json.loads(cache.read_text()))
    try:
        return run(cache)
    except ValueError as exc:
        p.error(str(exc))
