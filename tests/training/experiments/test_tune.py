"""The GRU search: a bad search space fails in one line; a killed search resumes, repeating
no finished trial."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from training.experiments.tune import search as tune
from training.experiments.tune.setup import load_setup, trial_name, trial_overrides

REPO = Path(__file__).resolve().parents[3]
TINY = {
    "name": "tiny", "algo": "ppo-rnn-concat", "train": "RR", "configurations": 2, "seeds": 1,
    "steps": 40 * 64, "max_minutes": 10.0, "sampler_seed": 0,
    "asha": {"grace_iterations": 100, "reduction_factor": 2},  # no early stop: both finish
    "resources_per_trial": {"cpu": 1},
    "config": {"runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
               "env": {"nthread": 1, "episode_length_s": 1.0}},
    "search": {"gru_layers": [1, 2], "gru_hidden_size": {"low": 8, "high": 16, "step": 8},
               "seq_len": [8, 16], "learning_rate": {"low": 1.0e-4, "high": 1.0e-3}},
}  # fmt: skip


def _write(tmp_path, **changes):
    cfg = {**TINY, **changes}
    path = tmp_path / "tune.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_the_shipped_search_space_loads():
    setup = load_setup()
    assert setup.layers == (1, 2) and setup.seq_lens == (32, 64, 128, 256)
    assert setup.hidden == (8, 128, 8)


@pytest.mark.parametrize(
    "search",
    [
        {**TINY["search"], "seq_len": []},
        {**TINY["search"], "gru_hidden_size": {"low": 64, "high": 8}},
        {**TINY["search"], "learning_rate": {"low": 0.0, "high": 1.0e-3}},
        {**TINY["search"], "dropout": [0.1]},
    ],
    ids=["empty-seq-len", "hidden-low-above-high", "zero-learning-rate", "unknown-key"],
)
def test_a_bad_search_space_is_a_one_line_error_before_any_training(tmp_path, capsys, search):
    path = _write(tmp_path, search=search)
    rc = tune.main(["--config", str(path), "--runs-dir", str(tmp_path / "runs")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1 and err.startswith("[tune] error:")
    assert not (tmp_path / "runs").exists()


def test_an_unreachable_address_is_a_one_line_error(tmp_path, capsys):
    rc = tune.main(["--config", str(_write(tmp_path)), "--address", "127.0.0.1:9",
                    "--runs-dir", str(tmp_path / "runs")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1
    assert "127.0.0.1:9" in err or "not installed" in err


def test_a_trial_rolls_out_a_multiple_of_its_sequence_length():
    setup = load_setup()
    params = {"gru_layers": 2, "gru_hidden_size": 16, "seq_len": 256, "learning_rate": 3e-4}
    o = trial_overrides(setup, params, seed=1)
    assert o["runner"]["num_steps_per_env"] == 256 and o["runner"]["seed"] == 1
    assert o["model"] == {"gru_layers": 2, "gru_hidden_size": 16, "seq_len": 256}
    assert trial_name(params, 1) == "2c-16h-256s_lr3.00e-04_s1"


def _cmd(path, tmp_path):
    return [sys.executable, str(REPO / "training" / "tune.py"), "--config", str(path),
            "--runs-dir", str(tmp_path / "runs"), "--results-dir", str(tmp_path / "results"),
            "--docs-dir", str(tmp_path / "docs")]  # fmt: skip


def _starts(run_dir):
    log = run_dir / "train.log"
    return [line for line in log.read_text().splitlines() if line.startswith("$ ")]


@pytest.mark.slow
def test_a_search_killed_mid_trial_resumes_without_repeating_a_finished_trial(tmp_path):
    pytest.importorskip("ray", reason="ray not installed (optional extra: .[cluster])")
    pytest.importorskip("optuna", reason="optuna not installed (optional extra: .[cluster])")
    path = _write(tmp_path)
    runs = tmp_path / "runs" / "tiny"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    driver = subprocess.Popen(_cmd(path, tmp_path), env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:  # the first trial done, the second under way
            dirs = sorted(p.parent for p in runs.glob("*/train.log"))
            if len(dirs) == 2:
                second = next(d for d in dirs if not (d / "policy").exists())
                if (second / "progress.csv").exists() and len(
                    (second / "progress.csv").read_text().splitlines()) > 3:  # fmt: skip
                    break
            assert driver.poll() is None, "the search ended before it could be killed"
            time.sleep(0.2)
        else:
            pytest.fail("the search did not reach its second trial in 240 s")
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    first = next(d for d in dirs if d != second)
    # The driver's death takes the trial's train.py down, and it saves its checkpoint.
    deadline = time.monotonic() + 60
    while not (second / "policy").exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    assert (second / "checkpoints" / "last.pt").exists()
    stopped_at = len((second / "progress.csv").read_text().splitlines()) - 1
    assert 3 <= stopped_at < 40
    done = subprocess.run(_cmd(path, tmp_path), env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(_starts(first)) == 1  # finished: replayed, not trained again
    assert len(_starts(second)) == 2 and "--resume" in _starts(second)[1]
    trials = (tmp_path / "results" / "tiny" / "trials.csv").read_text().splitlines()
    assert len(trials) == 3 and all(",2560," in row for row in trials[1:])  # both at budget
    rows = (second / "progress.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, 41))  # no row twice
    assert (tmp_path / "docs" / "tiny" / "returns.png").stat().st_size > 0


def test_configurations_rank_by_the_return_at_the_first_rung_not_the_untrained_start(tmp_path):
    """At a small budget every curve peaks at iteration 1; the table must not rank by that."""
    import csv
    import json

    from training.experiments.tune import report

    def trial(name, returns):
        d = tmp_path / "runs" / name
        d.mkdir(parents=True)
        lr = 1e-3 if name.startswith("a") else 2e-3
        (d / "params.json").write_text(json.dumps(
            {"gru_layers": 1, "gru_hidden_size": 8, "seq_len": 16, "learning_rate": lr,
             "seed": 0}))  # fmt: skip
        with (d / "progress.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["iteration", "env_steps", "episode_return"])
            w.writeheader()
            for i, r in enumerate(returns, 1):
                w.writerow({"iteration": i, "env_steps": i * 64, "episode_return": r})

    trial("a_falls_then_climbs", [-0.5, -5.0, -4.0, -1.0, -1.0, -1.0])  # peak -0.5 at it. 1
    trial("b_better_start", [-0.1, -6.0, -6.0, -6.0, -6.0, -6.0])  # higher peak, then nothing
    rows = {t["learning_rate"]: t for t in report.collect(tmp_path / "runs", rung_samples=4 * 64)}
    a, b = rows[1e-3], rows[2e-3]
    assert a["max_return_iteration"] == b["max_return_iteration"] == 1
    assert b["max_return"] > a["max_return"] and a["rung_return"] > b["rung_return"]
    setup = load_setup(
        _write(tmp_path, steps=6 * 64, asha={"grace_iterations": 4, "reduction_factor": 2})
    )
    md = report.table_md(setup, [a, b])
    assert md.index("| 1.00e-03 |") < md.index("| 2.00e-03 |")  # a ranks first
