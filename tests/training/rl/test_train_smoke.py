"""End-to-end: a 2-iteration run writes a checkpoint + export; --resume continues exactly."""

import copy

import numpy as np
import pytest
import torch
import yaml

from rl2_controller.checkpoint import CheckpointError, load_checkpoint, model_from_checkpoint
from rl2_controller.policy import DeployedPolicy
from training import train

TINY = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1},
}


def _run(tmp_path, name, *extra):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    return train.main([
        "--algo", "ppo-rnn-concat", "--friction", "RR", "--config", str(cfg),
        "--out", str(tmp_path / name), "--no-progress", *extra,
    ])  # fmt: skip


def test_smoke_run_writes_checkpoint_export_and_logs(tmp_path):
    runner = _run(tmp_path, "run", "--iterations", "2")
    out = tmp_path / "run"
    data = load_checkpoint(out / "checkpoints" / "last.pt")
    assert data["counters"]["iteration"] == 2
    assert data["metadata"]["train_friction"] == "RR"
    assert data["metadata"]["actuator"] == "learned"  # the default since v2
    rows = (out / "progress.csv").read_text().strip().splitlines()
    assert len(rows) == 3 and "episode_return" in rows[0] and "term/feet_air_time" in rows[0]
    assert any((out / "tb").iterdir())
    # checkpoint network and TorchScript export agree
    policy = DeployedPolicy.load(out / "policy")
    model = model_from_checkpoint(data)
    obs = np.random.default_rng(0).normal(size=(5, 48)).astype(np.float32)
    with torch.no_grad():
        for o in obs:
            x = model.normalizer(torch.from_numpy(o).unsqueeze(0))
            ref = model.step(x)[0].squeeze(0).double().numpy()
            np.testing.assert_allclose(policy.act(o), ref, rtol=1e-5, atol=1e-6)
    assert runner.iteration == 2


def test_resume_restores_the_learner_exactly(tmp_path):
    """After --resume, the next PPO update on the same rollout gives identical losses, and the
    restarted episodes have spread time-outs as at the start."""
    a = _run(tmp_path, "a", "--iterations", "2")
    b = train.main(["--resume", str(tmp_path / "a"), "--iterations", "0", "--no-progress",
                    "--out", str(tmp_path / "b")])  # fmt: skip
    assert b.iteration == 2 and b.env_steps == a.env_steps
    assert len(set(b.env.episode_step.tolist())) > 1  # time-outs spread, not all at once
    torch.testing.assert_close(b.model.get_hidden_state(), a.model.get_hidden_state())
    # Same rollout into both learners, same RNG for the mini-batch shuffle.
    obs = torch.from_numpy(a.env.reset())
    a._rollout(obs)
    b.alg.storage = copy.deepcopy(a.alg.storage)
    state = torch.get_rng_state()
    losses_a = a.alg.update()
    torch.set_rng_state(state)
    losses_b = b.alg.update()
    assert losses_a == losses_b


def test_resume_rejects_foreign_file(tmp_path):
    bad = tmp_path / "x.pt"
    torch.save({"hello": 1}, bad)
    with pytest.raises(CheckpointError, match="not an anymal_rl2 checkpoint"):
        train.main(["--resume", str(bad), "--no-progress"])


def test_resume_puts_every_env_back_on_its_curriculum_level(tmp_path):
    a = _run(tmp_path, "a", "--iterations", "1", "--terrain", "random_rough")
    levels = np.arange(a.env.num_envs) % a.env.terrain.origins_w.shape[0]
    a.env.set_terrain_levels(levels)
    a.save()
    b = train.main(["--resume", str(tmp_path / "a"), "--iterations", "0", "--no-progress",
                    "--out", str(tmp_path / "b")])  # fmt: skip
    assert b.env.placement.level.tolist() == levels.tolist()
    origins = b.env.terrain.origins_w[levels, b.env.placement.type]
    np.testing.assert_allclose(b.env.placement.origin_w, origins)
    offset = b.env.world.base_pos_w[:, :2] - origins[:, :2]  # spawn randomization, < 1 m
    assert np.abs(offset).max() < 1.0  # on its tile (tiles are 8 m apart)


def test_resume_after_a_kill_drops_the_progress_rows_logged_after_the_checkpoint(tmp_path):
    """kill -9 after iteration 2 was logged but before it was checkpointed: the resumed run
    starts from iteration 1's checkpoint and must not log iteration 2 twice."""
    import shutil

    _run(tmp_path, "a", "--iterations", "2")
    ckpts = tmp_path / "a" / "checkpoints"
    shutil.copy(ckpts / "iter_00001.pt", ckpts / "last.pt")  # the state the kill left behind
    train.main(["--resume", str(tmp_path / "a"), "--iterations", "2", "--no-progress"])
    rows = (tmp_path / "a" / "progress.csv").read_text().strip().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 3]
