"""Extra per-split files (walking motions) join generate_data's split; lengths must match."""

import numpy as np
import pytest

from actuator_net.dataset import Episodes


def _write(path, episodes, steps, family):
    z = np.zeros((steps, episodes, 12), dtype=np.float32)
    seg = np.zeros((steps, episodes), dtype=bool)
    seg[0] = True
    np.savez(path, target_rad=z, q_rad=z, qd_rad_s=z, tau_nm=z + len(family), segment_start=seg,
             family=np.array([family] * episodes))  # fmt: skip


def test_a_split_is_its_file_plus_every_extra_file_of_that_split(tmp_path):
    _write(tmp_path / "train.npz", 3, 10, "air_chirp")
    _write(tmp_path / "train_walking.npz", 2, 10, "walking_policy")
    _write(tmp_path / "val_walking.npz", 5, 10, "walking_policy")  # another split: not joined
    ep = Episodes.load_split(tmp_path, "train")
    assert ep.tau_nm.shape == (10, 5, 12) and ep.segment_start.shape == (10, 5)
    assert ep.family.tolist() == ["air_chirp"] * 3 + ["walking_policy"] * 2


def test_extra_files_of_another_length_are_refused(tmp_path):
    _write(tmp_path / "test.npz", 3, 10, "air_chirp")
    _write(tmp_path / "test_walking.npz", 2, 12, "walking_policy")
    with pytest.raises(ValueError, match="different lengths"):
        Episodes.load_split(tmp_path, "test")
