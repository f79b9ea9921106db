"""The rough-terrain curriculum's level rule (IsaacLab's terrain_levels_vel, thesis §3.3)."""

from __future__ import annotations

import numpy as np


def next_terrain_levels(
    levels: np.ndarray,
    walked_m: np.ndarray,
    commanded_m: np.ndarray,
    tile_size_m: float,
    num_levels: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Up a level after walking out of the tile (half its size), down after walking less than
    half the commanded distance; a robot that solves the last level restarts at a random one.
    """
    up = walked_m > tile_size_m / 2
    down = (walked_m < 0.5 * commanded_m) & ~up
    new = levels + up - down
    solved = new >= num_levels
    new[solved] = rng.integers(0, num_levels, int(solved.sum()))
    return np.maximum(new, 0)
