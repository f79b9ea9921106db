"""The terrain hand-off: a height field and its spawn point as one `.npz` file (ROS-free).

The simulator reads its ground as data; whoever builds terrains (`terrain_manager.terrain_file`)
writes this file. So the simulator never imports a terrain generator: the layering is
simulator <- terrain manager, never the other way round.

Keys: `heights_m` (rows along y, cols along x, m), `horizontal_scale_m` (m per cell),
`spawn_origin_w` (3, the world point the robot spawns above), `format` (FORMAT).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from anymal_sim.model import HeightField

FORMAT = "anymal_sim.height_field/1"


def save_terrain(path: str | Path, field: HeightField, spawn_origin_w: np.ndarray) -> Path:
    """Write `field` and its spawn point to `path` (.npz); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        np.savez(
            f,
            format=np.array(FORMAT),
            heights_m=np.asarray(field.heights_m, dtype=np.float64),
            horizontal_scale_m=np.float64(field.horizontal_scale_m),
            spawn_origin_w=np.asarray(spawn_origin_w, dtype=np.float64).reshape(3),
        )
    return path


def load_terrain(path: str | Path) -> tuple[HeightField, np.ndarray]:
    """(height field, spawn origin) from a file written by `save_terrain`.

    Raises:
        ValueError: missing keys, another format, or an invalid height field.
        OSError: the file cannot be read.

    """
    with np.load(Path(path), allow_pickle=False) as data:
        missing = {"format", "heights_m", "horizontal_scale_m", "spawn_origin_w"} - set(data)
        if missing:
            raise ValueError(f"not a terrain file (missing {sorted(missing)})")
        if str(data["format"]) != FORMAT:
            raise ValueError(f"terrain file format {str(data['format'])!r}, expected {FORMAT!r}")
        field = HeightField(np.array(data["heights_m"]), float(data["horizontal_scale_m"]))
        spawn = np.array(data["spawn_origin_w"], dtype=np.float64)
    if spawn.shape != (3,) or not np.all(np.isfinite(spawn)):
        raise ValueError(f"spawn_origin_w must be 3 finite values, got {spawn}")
    return field, spawn
