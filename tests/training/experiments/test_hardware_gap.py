"""Hardware mode: the same policy, robots and seeds with its training actuator and the SEA."""

import json

import yaml

from training import train
from training.evaluation.rollout import evaluate_run
from training.experiments import hardware_gap

TINY = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1, "episode_length_s": 1.0},
}


def test_gap_compares_learned_net_with_the_sea_on_the_same_episodes(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    train.main(["--algo", "ppo-rnn-concat", "--friction", "RR", "--config", str(cfg),
                "--actuator", "learned", "--iterations", "1", "--out", str(tmp_path / "run"),
                "--no-progress"])  # fmt: skip
    out = tmp_path / "gap.json"
    result = hardware_gap.main([str(tmp_path / "run"), "--conditions", "1.0", "--envs", "2",
                                "--out", str(out)])  # fmt: skip
    assert result["trained_with"] == "learned" and result["hardware"] == "sea"
    row = result["conditions"]["1.0"]
    sim, hw = row["learned"]["return"], row["sea"]["return"]
    assert row["return_loss_pct"] == round(100 * (sim - hw) / abs(sim), 2)
    assert json.loads(out.read_text())["mean_return_loss_pct"] == result["mean_return_loss_pct"]
    # The override really swaps the drive: same seed, different actuator, different episode.
    ckpt = tmp_path / "run" / "checkpoints" / "last.pt"
    a = evaluate_run(ckpt, "1.0", 2, actuator="learned")
    b = evaluate_run(ckpt, "1.0", 2, actuator="sea")
    assert a["return"].tolist() != b["return"].tolist()
    assert a["return"].tolist() == evaluate_run(ckpt, "1.0", 2)["return"].tolist()


def test_walking_actuator_data_logs_every_physics_step_with_segment_starts(tmp_path):
    import numpy as np

    from actuator_net.dataset import Episodes
    from rl2_controller.policy import export_untrained_policy
    from training.experiments import walking_actuator_data as wad

    policy = export_untrained_policy(tmp_path / "policy")
    data = wad.walking_episodes(policy, num_envs=2, seconds=0.2, seed=0)
    assert data["tau_nm"].shape == (40, 2, 12) and data["segment_start"][0].all()
    assert np.all(np.abs(data["tau_nm"]) <= 80.0) and np.isfinite(data["q_rad"]).all()
    np.savez(tmp_path / "test_walking.npz", **data)
    ep = Episodes.load(tmp_path / "test_walking.npz")
    assert ep.family.tolist() == ["walking_policy"] * 2
    # The logged torque is what the SEA produced for the logged target and state.
    assert not np.allclose(ep.tau_nm[5:], 0.0)
