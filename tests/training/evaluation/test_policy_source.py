"""Every evaluation tool takes a shipped policy directory or a lone exported policy.pt.

A clone has policies/<name>/ (policy.pt + policy.json) and no checkpoints/last.pt; each tool must
evaluate it through the one shared loader (training.evaluation.policy_source), not fail on a
missing file.
"""

import pytest

from rl2_controller.policy import export_untrained_policy
from training.evaluation.policy_source import load_policy
from training.experiments import friction_sweep, hardware_gap, memory_probe, rl2_carryover


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    return export_untrained_policy(tmp_path_factory.mktemp("shipped") / "pol", "ppo-rnn-concat")


def test_the_loader_reads_a_policy_dir_and_its_pt_alike(shipped):
    a, b = load_policy(shipped), load_policy(shipped / "policy.pt")
    assert a.checkpoint is None and a.module is not None and a.metadata == b.metadata
    assert a.train_config == {
        "env": {"friction": "1.0", "observation": "with_lin_vel", "height_scan": False}
    }
    assert a.actuator == "ideal_pd"  # an untrained export says "none"


def test_friction_sweep_takes_a_policy_directory(shipped, tmp_path):
    results = friction_sweep.main(
        [str(shipped), "--mu", "0.5", "--envs", "2", "--out", str(tmp_path / "fs")]
    )
    assert [(r["run"], r["test"], r["return"].size) for r in results] == [
        (str(shipped), "mu0.5", 2)
    ]


def test_rl2_carryover_takes_an_exported_policy_pt(shipped, tmp_path):
    items = rl2_carryover.main(
        [str(shipped / "policy.pt"), "--grounds", "1.0", "--episodes", "2", "--envs", "2",
         "--out", str(tmp_path / "co")]
    )  # fmt: skip
    assert items[0]["algo"] == "ppo-rnn-concat" and len(items[0]["return"]) == 4


def test_hardware_gap_takes_a_policy_directory(shipped):
    result = hardware_gap.hardware_gap(shipped, ["1.0"], 2)
    assert result["trained_with"] == "ideal_pd"
    assert set(result["conditions"]["1.0"]) >= {"ideal_pd", "sea"}


def test_memory_probe_takes_a_run_directory_too(tiny_run):
    data = memory_probe.rollout(tiny_run, num_envs=2, duration_s=0.2, stride=1)
    assert data["gru"].shape == (2, 10, 16) and data["recurrent"]
