"""The campaign through Ray Tune: same summaries and tables as the plain driver, clear errors."""

import importlib.util
import shutil

import pytest
import yaml

from training.experiments.campaign import cli as campaign_mod
from training.experiments.campaign.plan import load_campaign
from training.experiments.campaign.runs import Campaign

HAVE_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(
    not HAVE_RAY, reason="ray not installed (optional extra: pip install -e .[cluster])"
)

# Single-threaded update: the two drivers' runs are then bit-identical, and so are the tables.
TINY_TRAIN = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0,
               "update_threads": 1},
    "model": {"seq_len": 8},
    "env": {"nthread": 1, "episode_length_s": 1.0},
}  # fmt: skip


def _campaign_yaml(tmp_path, algos=("ppo", "ppo-rnn-concat")):
    cfg = {
        "defaults": {"seeds": [0], "steps": 2 * 64, "max_minutes": 10.0, "eval_envs": 2,
                     "test": ["1.0", "0.1"], "config": TINY_TRAIN},
        "experiments": [{"name": "tiny", "thesis_table": "4.6", "train": "RR",
                         "algos": list(algos)}],
    }  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _dirs(root):
    return ["--runs-dir", str(root / "runs"), "--results-dir", str(root / "results"),
            "--tables-dir", str(root / "docs")]  # fmt: skip


def test_an_unreachable_address_is_a_one_line_error(tmp_path, capsys):
    path = _campaign_yaml(tmp_path)
    rc = campaign_mod.main(["--config", str(path), "--address", "127.0.0.1:9", *_dirs(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert "127.0.0.1:9" in err or "not installed" in err
    assert not (tmp_path / "runs").exists()  # nothing trained


def test_a_malformed_address_is_a_one_line_error(tmp_path, capsys):
    pytest.importorskip("ray", reason="ray not installed (optional extra: .[cluster])")
    path = _campaign_yaml(tmp_path)
    rc = campaign_mod.main(["--config", str(path), "--address", "nohostport", *_dirs(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1 and "HOST:PORT" in err


@needs_ray
@pytest.mark.slow
def test_ray_run_of_two_trials_writes_the_tables_the_plain_driver_writes(tmp_path):
    path = _campaign_yaml(tmp_path)
    direct, ray = tmp_path / "direct", tmp_path / "ray"
    assert campaign_mod.main(["--config", str(path), *_dirs(direct)]) == 0
    assert campaign_mod.main(["--config", str(path), "--ray", *_dirs(ray)]) == 0
    for run in ("ppo_rr_s0", "ppo_rnn_concat_rr_s0"):
        assert (ray / "results" / run / "summary.json").exists()
        a = (direct / "results" / run / "per_episode.json").read_text()
        assert a == (ray / "results" / run / "per_episode.json").read_text()
    for name in ("table.md", "training_progress.md"):
        assert (direct / "docs" / "tiny" / name).read_text() == (
            ray / "docs" / "tiny" / name
        ).read_text()
    # Tables from summaries alone, whichever driver wrote them; and a second --ray call skips.
    shutil.rmtree(ray / "runs")
    c = Campaign(load_campaign(path), ray / "runs", ray / "results", ray / "docs")
    assert [state for _, _, state in c.plan()] == ["done", "done"]
    assert campaign_mod.main(["--config", str(path), "--ray", *_dirs(ray)]) == 0
    assert not (ray / "runs" / "ppo_rr_s0").exists()  # nothing trained again


def test_the_ray_trial_resumes_a_run_the_plain_driver_left_partial(tmp_path):
    """One resume mechanism: a trial on a run dir with checkpoints/last.pt continues it."""
    from training import train
    from training.experiments.campaign.ray_driver import one_run_campaign

    path = _campaign_yaml(tmp_path, algos=("ppo",))
    c = Campaign(load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY_TRAIN))
    train.main(["--algo", "ppo", "--friction", "RR", "--seed", "0", "--config", str(cfg),
                "--iterations", "1", "--out", str(tmp_path / "runs" / "ppo_rr_s0"),
                "--actuator", "ideal_pd", "--no-progress"])  # fmt: skip
    (exp,) = c.experiments
    sub = one_run_campaign(c, exp, "ppo_rr_s0")
    assert [state for _, _, state in sub.plan()] == ["resume"]
    assert sub.tests_of(exp.runs[0]) == ("1.0", "0.1")
    assert sub.run() == ["ppo_rr_s0"]
    assert "--resume" in (tmp_path / "runs" / "ppo_rr_s0.log").read_text()


@needs_ray
@pytest.mark.slow
def test_a_killed_ray_driver_leaves_a_checkpoint_that_the_next_call_resumes(tmp_path):
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    cfg = yaml.safe_load(_campaign_yaml(tmp_path, algos=("ppo",)).read_text())
    cfg["defaults"]["steps"] = 40 * 64
    cfg["defaults"]["test"] = ["1.0"]
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    run = tmp_path / "runs" / "ppo_rr_s0"
    cmd = [sys.executable, campaign_mod.__file__, "--config", str(path), "--ray",
           *_dirs(tmp_path)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    driver = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            curve = run / "progress.csv"
            if curve.exists() and len(curve.read_text().splitlines()) > 3:
                break
            assert driver.poll() is None, "the campaign ended before it could be killed"
            time.sleep(0.2)
        else:
            pytest.fail("the run did not start in 240 s")
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    deadline = time.monotonic() + 60  # train.py gets SIGTERM, saves and exports
    while not (run / "policy").exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    assert (run / "checkpoints" / "last.pt").exists()
    c = Campaign(load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    assert [state for _, _, state in c.plan()] == ["resume"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads((tmp_path / "results" / "ppo_rr_s0" / "summary.json").read_text())
    assert summary["iterations"] == 40
    assert "--resume" in (tmp_path / "runs" / "ppo_rr_s0.log").read_text()
    rows = (tmp_path / "results" / "ppo_rr_s0" / "curve.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, 41))  # no iteration twice
