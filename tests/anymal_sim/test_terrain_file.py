"""The terrain hand-off file: what is saved is what the sim loads; anything else is refused."""

import numpy as np
import pytest

from anymal_sim.model import HeightField
from anymal_sim.terrain_file import load_terrain, save_terrain


def test_a_saved_height_field_loads_back_bit_for_bit(tmp_path):
    heights = np.random.default_rng(0).uniform(0, 0.2, (31, 41))
    path = save_terrain(tmp_path / "t.npz", HeightField(heights, 0.1), np.array([1.0, -2.0, 0.3]))
    field, spawn = load_terrain(path)
    assert np.array_equal(field.heights_m, heights) and field.horizontal_scale_m == 0.1
    assert spawn.tolist() == [1.0, -2.0, 0.3]


def test_a_file_without_the_keys_is_refused(tmp_path):
    np.savez(tmp_path / "other.npz", heights_m=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="not a terrain file"):
        load_terrain(tmp_path / "other.npz")


def test_an_invalid_height_field_is_refused(tmp_path):
    path = save_terrain(tmp_path / "t.npz", HeightField(np.zeros((3, 3)), 0.1), np.zeros(3))
    with np.load(path) as data:
        fields = dict(data)
    fields["heights_m"] = np.full((3, 3), np.nan)
    np.savez(tmp_path / "nan.npz", **fields)
    with pytest.raises(ValueError, match="NaN"):
        load_terrain(tmp_path / "nan.npz")
