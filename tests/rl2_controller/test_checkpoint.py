"""Checkpoints load without unpickling code, describe themselves, and reject bad files."""

import pickle

import pytest
import torch

from anymal_sim import constants
from rl2_controller.checkpoint import (
    CheckpointError,
    load_checkpoint,
    model_from_checkpoint,
    policy_metadata,
    save_checkpoint,
)
from rl2_controller.networks import default_model, make_actor_critic


def _save(tmp_path):
    cfg = default_model("ppo-rnn-hidden")
    m = make_actor_critic(48, 12, cfg)
    meta = policy_metadata(cfg, 48, 12, "RR", "ideal_pd")
    return save_checkpoint(tmp_path / "c.pt", meta, model=m.state_dict()), m


def test_roundtrip_rebuilds_the_same_network(tmp_path):
    path, m = _save(tmp_path)
    data = load_checkpoint(path)
    meta = data["metadata"]
    assert meta["gru"] == {"layers": 1, "hidden_size": 48, "seq_len": 64}
    assert meta["default_joint_pos_rad"] == list(constants.DEFAULT_JOINT_POS_RAD)
    assert meta["action_scale"] == constants.ACTION_SCALE and meta["train_friction"] == "RR"
    assert meta["obs_layout"][0] == ["base_lin_vel", 0, 3]
    m2 = model_from_checkpoint(data)
    for a, b in zip(m.state_dict().values(), m2.state_dict().values()):
        torch.testing.assert_close(a, b)


def test_atomic_write_leaves_no_temp_files(tmp_path):
    _save(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]


def test_corrupt_file_gives_clear_error(tmp_path):
    path, _ = _save(tmp_path)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(path)


class _Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def test_pickled_code_is_refused(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save({"kind": "anymal_rl2.checkpoint", "x": _Evil()}, path)
    with pytest.raises(CheckpointError, match="pickled"):
        load_checkpoint(path)
    with open(tmp_path / "plain.pkl", "wb") as f:
        pickle.dump({"a": 1}, f)


def test_foreign_checkpoint_gives_clear_error(tmp_path):
    path = tmp_path / "foreign.pt"
    torch.save({"state_dict": {"w": torch.zeros(2)}}, path)
    with pytest.raises(CheckpointError, match="not an anymal_rl2 checkpoint"):
        load_checkpoint(path)


def test_missing_checkpoint(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "none.pt")


def test_sensor_checkpoint_from_before_the_raw_height_scan_keeps_its_normalization(tmp_path):
    """Older PPO-Sensor checkpoints normalized all 235 dims; loading them must not change that."""
    cfg = default_model("ppo", normalize_height_scan=True)
    m = make_actor_critic(235, 12, cfg)
    m.normalizer.update(torch.randn(200, 235) * 2.0 + 0.5)
    meta = policy_metadata(cfg, 235, 12, "1.0", "ideal_pd")
    del meta["model_config"]["normalize_height_scan"]
    path = save_checkpoint(tmp_path / "old.pt", meta, model=m.state_dict())
    m2 = model_from_checkpoint(load_checkpoint(path))
    assert m2.cfg.normalize_height_scan and not m2.normalizer.raw.any()
    assert meta["obs_layout"][-1] == ["height_scan", 48, 235]
    obs = torch.randn(4, 235)
    torch.testing.assert_close(m2.normalizer(obs), m.normalizer(obs))


def _flip_byte_in_tensor_data(path, entry_suffix="/data/0", offset=5):
    """Flip one byte inside a stored tensor record; the zip CRC goes stale (torch ignores it)."""
    import struct
    import zipfile

    with zipfile.ZipFile(path) as z:
        info = next(i for i in z.infolist() if i.filename.endswith(entry_suffix))
    raw = bytearray(path.read_bytes())
    name_len, extra_len = struct.unpack(
        "<HH", raw[info.header_offset + 26 : info.header_offset + 30]
    )
    start = info.header_offset + 30 + name_len + extra_len
    assert info.compress_type == zipfile.ZIP_STORED and info.file_size > offset
    raw[start + offset] ^= 0x10
    path.write_bytes(bytes(raw))


def test_a_flipped_byte_in_tensor_data_is_refused(tmp_path):
    path, _ = _save(tmp_path)
    _flip_byte_in_tensor_data(path)
    torch.load(path, weights_only=True)  # torch itself loads it silently
    with pytest.raises(CheckpointError, match="corrupt.*checksum"):
        load_checkpoint(path)


def test_a_checkpoint_from_before_checksums_loads_with_a_warning(tmp_path):
    from rl2_controller.checkpoint import CHECKSUM_KEY, atomic_torch_save

    path, m = _save(tmp_path)
    data = torch.load(path, weights_only=True)
    assert CHECKSUM_KEY in data
    del data[CHECKSUM_KEY]
    atomic_torch_save(data, path)
    with pytest.warns(UserWarning, match="no checksum"):
        loaded = load_checkpoint(path)
    torch.testing.assert_close(loaded["model"], m.state_dict())
