"""Write one terrain tile as the simulator's terrain file (`anymal_sim.terrain_file`).

The sim node loads its ground from `terrain_file`; this builds the tile (one level of
`build_terrain`, no curriculum) and writes it. The slip test calls it for `--terrain KIND`;
by hand:

    python -m terrain_manager.terrain_file pyramid_slope terrain.npz --difficulty 1.0
    ros2 run anymal_sim anymal_sim_node --ros-args -p terrain_file:=terrain.npz
"""

from __future__ import annotations

import argparse
from pathlib import Path

from anymal_sim.model import HeightField
from anymal_sim.terrain_file import save_terrain
from terrain_manager.terrain import MIXED, TERRAIN_TYPES, TerrainConfig, build_terrain

DEFAULT_DIFFICULTY = 0.5


def write_terrain_file(
    path: str | Path, kind: str, difficulty: float = DEFAULT_DIFFICULTY, seed: int = 0
) -> Path:
    """Build one `kind` tile of `difficulty` in [0, 1] (seeded) and write it to `path`.

    Raises:
        ValueError: an unknown kind or a difficulty outside [0, 1].

    """
    terrain = build_terrain(
        TerrainConfig(
            kind=kind, num_levels=1, max_difficulty=difficulty, seed=seed, curriculum=False
        )
    )
    field = HeightField(terrain.heights_m, terrain.horizontal_scale_m)
    return save_terrain(path, field, terrain.origins_w[0, 0])


def main(argv: list[str] | None = None) -> int:
    """CLI: write KIND to OUT."""
    ap = argparse.ArgumentParser(prog="python -m terrain_manager.terrain_file")
    ap.add_argument("kind", choices=(MIXED, *TERRAIN_TYPES))
    ap.add_argument("out", type=Path)
    ap.add_argument("--difficulty", type=float, default=DEFAULT_DIFFICULTY)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    print(write_terrain_file(a.out, a.kind, a.difficulty, a.seed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
