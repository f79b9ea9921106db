"""Where each robot spawns on rough ground, and the curriculum's level rule (IsaacLab's
terrain_levels_vel, thesis §3.3). Host bookkeeping: it changes only at resets.
"""

from __future__ import annotations

import numpy as np

from anymal_sim.array_namespace import Array, zeros
from terrain_manager.terrain import Terrain

OUT_OF_BOUNDS_MARGIN_M = 3.0  # IsaacLab's distance_buffer of terrain_out_of_bounds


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


class TerrainPlacement:
    """Per env: its terrain type (column), level (row) and the tile's spawn point.

    Envs are spread evenly over the types and start at random levels <= `max_init_level`. On
    flat ground (`terrain` None) every origin is (0, 0, 0) and nothing changes.
    """

    def __init__(
        self,
        terrain: Terrain | None,
        num_envs: int,
        max_init_level: int,
        rng: np.random.Generator,
    ) -> None:
        self.terrain, self.num_envs, self.rng = terrain, num_envs, rng
        self.type = np.zeros(num_envs, dtype=np.int64)
        self.level = np.zeros(num_envs, dtype=np.int64)
        self.origin_w = np.zeros((num_envs, 3))
        if terrain is None:
            return
        levels, types = terrain.origins_w.shape[:2]
        self.type = (np.arange(num_envs) * types) // num_envs
        top = min(max_init_level, levels - 1)
        self.set_levels(rng.integers(0, top + 1, num_envs))

    @property
    def num_levels(self) -> int:
        return 1 if self.terrain is None else self.terrain.origins_w.shape[0]

    def set_levels(self, levels: np.ndarray) -> None:
        """Put each env on the tile of its type at `levels`; a clear error outside the grid."""
        levels = np.asarray(levels, dtype=np.int64)
        n, top = self.num_envs, self.num_levels
        if levels.shape != (n,) or levels.min() < 0 or levels.max() >= top:
            raise ValueError(
                f"terrain levels must be {n} integers in [0, {top}), got "
                f"shape {levels.shape}, range [{levels.min()}, {levels.max()}]"
            )
        if self.terrain is None:
            return
        self.level = levels.copy()
        self.origin_w = self.terrain.origins_w[self.level, self.type].copy()

    def update(
        self, ids: np.ndarray, base_xy_w: np.ndarray, commanded_m: np.ndarray, tile_size_m: float
    ) -> None:
        """The level rule for envs `ids` that just ended, from where their bases stand."""
        if self.terrain is None or ids.size == 0:
            return
        walked = np.linalg.norm(base_xy_w - self.origin_w[ids, :2], axis=1)
        self.level[ids] = next_terrain_levels(
            self.level[ids], walked, commanded_m, tile_size_m, self.num_levels, self.rng
        )
        self.origin_w[ids] = self.terrain.origins_w[self.level[ids], self.type[ids]]

    def out_of_bounds(self, base_pos_w: Array) -> Array:
        """(N,) base within OUT_OF_BOUNDS_MARGIN_M of the height field's edge (numpy or torch).

        Past the edge there is no ground: a robot would fall for the rest of the episode. As in
        IsaacLab's `terrain_out_of_bounds` the episode ends as a time-out (not a fall).
        """
        if self.terrain is None:
            return zeros((base_pos_w.shape[0],), base_pos_w, "bool")
        half_x, half_y = self.terrain.half_extent_m
        pos = abs(base_pos_w)
        margin = OUT_OF_BOUNDS_MARGIN_M
        return (pos[:, 0] > half_x - margin) | (pos[:, 1] > half_y - margin)
