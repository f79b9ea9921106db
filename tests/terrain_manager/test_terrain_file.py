"""terrain_manager writes the sim's terrain file: the tile the sim used to build itself."""

import numpy as np
import pytest

from anymal_sim.terrain_file import load_terrain
from terrain_manager.terrain import TerrainConfig, build_terrain
from terrain_manager.terrain_file import main, write_terrain_file


def test_the_file_holds_one_level_of_build_terrain_and_its_spawn_point(tmp_path):
    path = write_terrain_file(tmp_path / "p.npz", "pyramid_slope", difficulty=1.0, seed=3)
    field, spawn = load_terrain(path)
    cfg = TerrainConfig(
        kind="pyramid_slope", num_levels=1, max_difficulty=1.0, seed=3, curriculum=False
    )
    terrain = build_terrain(cfg)
    assert np.array_equal(field.heights_m, terrain.heights_m)
    assert field.horizontal_scale_m == terrain.horizontal_scale_m
    assert np.array_equal(spawn, terrain.origins_w[0, 0])


def test_an_unknown_kind_or_difficulty_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown terrain"):
        write_terrain_file(tmp_path / "x.npz", "lava")
    with pytest.raises(ValueError, match="max_difficulty"):
        write_terrain_file(tmp_path / "x.npz", "boxes", difficulty=2.0)


def test_the_cli_writes_the_file(tmp_path, capsys):
    assert main(["boxes", str(tmp_path / "b.npz"), "--seed", "1"]) == 0
    assert load_terrain(tmp_path / "b.npz")[0].heights_m.shape[0] > 2
