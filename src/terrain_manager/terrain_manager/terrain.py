"""Rough-terrain generators (thesis §3.4.2.2; IsaacLab ROUGH_TERRAINS_CFG) as height maps.

A terrain is a grid of square tiles: rows are difficulty levels, columns are terrain types. Each
tile is one height map at 0.1 m resolution with its spawn origin at the centre; the whole grid
becomes one MuJoCo height field (anymal_sim.model.HeightField). Every env lives in its own MuJoCo
world, so robots on the same tile never meet.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anymal_sim.array_namespace import Array, array_namespace, is_torch, like, to_int

TERRAIN_TYPES: tuple[str, ...] = ("boxes", "random_rough", "pyramid_slope", "pyramid_slope_inv")
MIXED: str = "mixed"
HORIZONTAL_SCALE_M: float = 0.1


@dataclass(frozen=True)
class TerrainConfig:
    """Which terrain, how big, how hard. `kind` is one of TERRAIN_TYPES, 'mixed' or 'flat'."""

    kind: str = MIXED
    tile_size_m: float = 8.0
    num_levels: int = 5
    max_difficulty: float = 1.0
    # Flat ground around the tile grid, IsaacLab's border_width: a robot on an edge tile can walk
    # 20 m in a 20 s episode, and beyond the height field there is no ground at all.
    border_m: float = 20.0
    seed: int = 0
    curriculum: bool = True
    max_init_level: int = 2

    def __post_init__(self) -> None:
        if self.kind not in (*TERRAIN_TYPES, MIXED, "flat"):
            raise ValueError(
                f"unknown terrain {self.kind!r}; expected one of {['flat', MIXED, *TERRAIN_TYPES]}"
            )
        if not self.tile_size_m >= 2.5:
            raise ValueError(
                f"tile_size_m must be >= 2.5 m (2 m platform), got {self.tile_size_m}"
            )
        if self.num_levels < 1:
            raise ValueError(f"num_levels must be >= 1, got {self.num_levels}")
        if not 0.0 <= self.max_difficulty <= 1.0:
            raise ValueError(f"max_difficulty must be in [0, 1], got {self.max_difficulty}")
        if self.border_m < 0:
            raise ValueError(f"border_m must be >= 0, got {self.border_m}")


def _check_difficulty(d: float) -> None:
    if not 0.0 <= d <= 1.0:
        raise ValueError(f"difficulty must be in [0, 1], got {d}")


def _tile_shape(size_m: float) -> int:
    if not size_m > 0:
        raise ValueError(f"tile size must be > 0, got {size_m}")
    return int(round(size_m / HORIZONTAL_SCALE_M)) + 1


def _platform_mask(n: int, platform_m: float) -> np.ndarray:
    c = (np.arange(n) - (n - 1) / 2) * HORIZONTAL_SCALE_M
    inside = np.abs(c) <= platform_m / 2 + 1e-9
    return inside[:, None] & inside[None, :]


def boxes(
    difficulty: float,
    rng: np.random.Generator,
    size_m: float = 8.0,
    cell_m: float = 0.45,
    platform_m: float = 2.0,
) -> np.ndarray:
    """Random grid of 0.45 m cells, each top offset U(-h, h), h = 0.05 + 0.15 d; platform at h."""
    _check_difficulty(difficulty)
    n = _tile_shape(size_m)
    h = 0.05 + 0.15 * difficulty
    cells = int(np.ceil(size_m / cell_m))
    offsets = rng.uniform(-h, h, (cells, cells))
    idx = np.minimum((np.arange(n) * HORIZONTAL_SCALE_M / cell_m).astype(int), cells - 1)
    heights = offsets[np.ix_(idx, idx)]
    heights[_platform_mask(n, platform_m)] = h
    return heights


def random_rough(
    difficulty: float,
    rng: np.random.Generator,
    size_m: float = 8.0,
    noise_range_m: tuple[float, float] = (0.02, 0.10),
    step_m: float = 0.02,
) -> np.ndarray:
    """Heights drawn from {0.02, 0.04, ..., 0.10} m per 0.1 m cell (IsaacLab ignores d here)."""
    _check_difficulty(difficulty)
    n = _tile_shape(size_m)
    levels = np.arange(noise_range_m[0], noise_range_m[1] + 1e-9, step_m)
    return rng.choice(levels, size=(n, n))


def pyramid_slope(
    difficulty: float,
    rng: np.random.Generator,
    size_m: float = 8.0,
    platform_m: float = 2.0,
    inverted: bool = False,
) -> np.ndarray:
    """Four-sided slope of rise/run 0.4 d up to a flat 2 m platform (a valley if inverted)."""
    _check_difficulty(difficulty)
    n = _tile_shape(size_m)
    slope = 0.4 * difficulty
    c = np.abs((np.arange(n) - (n - 1) / 2) * HORIZONTAL_SCALE_M)
    dist_to_edge = size_m / 2 - np.maximum(c[:, None], c[None, :])
    rise = np.minimum(dist_to_edge, size_m / 2 - platform_m / 2) * slope
    return -rise if inverted else rise


GENERATORS = {
    "boxes": boxes,
    "random_rough": random_rough,
    "pyramid_slope": pyramid_slope,
    "pyramid_slope_inv": lambda d, rng, size_m=8.0: pyramid_slope(d, rng, size_m, inverted=True),
}


def generate_tile(kind: str, difficulty: float, seed: int, size_m: float = 8.0) -> np.ndarray:
    """One (n, n) tile; the same (kind, difficulty, seed) always gives the same field."""
    if kind not in GENERATORS:
        raise ValueError(f"unknown terrain type {kind!r}; expected one of {list(GENERATORS)}")
    return GENERATORS[kind](difficulty, np.random.default_rng(seed), size_m=size_m)


@dataclass(frozen=True)
class Terrain:
    """A grid of tiles as one height map centred on the world origin."""

    heights_m: np.ndarray  # (rows along y, cols along x)
    horizontal_scale_m: float
    origins_w: np.ndarray  # (levels, types, 3): spawn point (platform centre, height) per tile
    types: tuple[str, ...]
    difficulties: np.ndarray  # (levels,)
    _device_heights: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def half_extent_m(self) -> tuple[float, float]:
        """Half size (x, y) of the height map in m; the world origin is its centre."""
        rows, cols = self.heights_m.shape
        return (cols - 1) / 2 * self.horizontal_scale_m, (rows - 1) / 2 * self.horizontal_scale_m

    def height_at(self, x_m: Array, y_m: Array) -> Array:
        """Ground height (m) at world points by bilinear interpolation (clamped at the border).

        numpy points read the height map, torch points a copy of it on their device (made
        once per device and dtype).
        """
        xp = array_namespace(x_m, y_m)
        rows, cols = self.heights_m.shape
        inv = 1.0 / self.horizontal_scale_m
        fx = xp.clip(x_m * inv + (cols - 1) / 2, 0.0, cols - 1 - 1e-9)
        fy = xp.clip(y_m * inv + (rows - 1) / 2, 0.0, rows - 1 - 1e-9)
        # floor (both are >= 0); the clip keeps the last cell in float32, where 1e-9 rounds away
        c0, r0 = xp.clip(to_int(fx), 0, cols - 2), xp.clip(to_int(fy), 0, rows - 2)
        tx, ty = fx - c0, fy - r0
        flat = self._flat_heights(x_m)
        i00 = r0 * cols + c0
        h00, h01 = flat[i00], flat[i00 + 1]
        h10, h11 = flat[i00 + cols], flat[i00 + cols + 1]
        top = h00 + (h01 - h00) * tx
        return top + (h10 + (h11 - h10) * tx - top) * ty

    def _flat_heights(self, ref: Array) -> Array:
        if not is_torch(ref):
            return self.heights_m.ravel()
        key = (str(ref.device), ref.dtype)
        if key not in self._device_heights:
            self._device_heights[key] = like(self.heights_m.ravel(), ref)
        return self._device_heights[key]


def build_terrain(cfg: TerrainConfig) -> Terrain:
    """Levels x types tiles (the four sub-terrains for 'mixed', else one type) plus a border."""
    types = TERRAIN_TYPES if cfg.kind == MIXED else (cfg.kind,)
    n = _tile_shape(cfg.tile_size_m)
    border = int(round(cfg.border_m / HORIZONTAL_SCALE_M))
    levels = cfg.num_levels
    difficulties = (
        np.linspace(0.0, cfg.max_difficulty, levels)
        if levels > 1
        else np.array([cfg.max_difficulty])
    )
    step = n - 1  # neighbouring tiles share their edge row
    rows = levels * step + 1 + 2 * border
    cols = len(types) * step + 1 + 2 * border
    heights = np.zeros((rows, cols))
    origins = np.zeros((levels, len(types), 3))
    for i, d in enumerate(difficulties):
        for j, kind in enumerate(types):
            tile = (
                np.zeros((n, n))
                if cfg.kind == "flat"
                else generate_tile(
                    kind, float(d), cfg.seed * 10_007 + i * 101 + j, cfg.tile_size_m
                )
            )
            r, c = border + i * step, border + j * step
            heights[r : r + n, c : c + n] = tile
            centre_r, centre_c = r + (n - 1) // 2, c + (n - 1) // 2
            origins[i, j] = (
                (centre_c - (cols - 1) / 2) * HORIZONTAL_SCALE_M,
                (centre_r - (rows - 1) / 2) * HORIZONTAL_SCALE_M,
                tile[(n - 1) // 2, (n - 1) // 2],
            )
    return Terrain(heights, HORIZONTAL_SCALE_M, origins, tuple(types), difficulties)
