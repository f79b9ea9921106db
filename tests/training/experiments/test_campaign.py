"""The campaign driver: skips finished runs, resumes partial ones, tables from summaries only."""

import dataclasses
import json

import pytest
import yaml

from training import train
from training.experiments.campaign.plan import DEFAULT_CONFIG, load_campaign
from training.experiments.campaign.runs import Campaign
from training.experiments.campaign.tables import training_progress_md

TINY_TRAIN = {
    "runner": {"num_envs": 4, "num_steps_per_env": 16, "save_interval_minutes": 0.0},
    "model": {"seq_len": 8},
    "env": {"nthread": 1, "episode_length_s": 1.0},
}
PER_ITERATION = 4 * 16


def _campaign(tmp_path, algos=("ppo", "ppo-rnn-concat-reset"), steps=2 * PER_ITERATION):
    cfg = {
        "defaults": {"seeds": [0], "steps": steps, "max_minutes": 10.0, "eval_envs": 2,
                     "test": ["1.0", "0.1"], "config": TINY_TRAIN},
        "experiments": [{"name": "tiny", "thesis_table": "4.6", "train": "RR",
                         "algos": list(algos)}],
    }  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    dirs = (tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    return Campaign(load_campaign(path), *dirs)


def test_campaign_trains_evaluates_tabulates_and_then_skips_finished_runs(tmp_path):
    c = _campaign(tmp_path)
    assert [state for _, _, state in c.plan()] == ["start", "start"]
    finished = c.run()
    assert finished == ["ppo_rr_s0", "ppo_rnn_concat_reset_rr_s0"]
    summary = json.loads((tmp_path / "results" / "ppo_rr_s0" / "summary.json").read_text())
    assert summary["env_steps"] == 2 * PER_ITERATION and summary["iterations"] == 2
    assert set(summary["evaluation"]) == {"1.0", "0.1"}
    assert summary["command"].startswith("python ")
    episodes = json.loads((tmp_path / "results" / "ppo_rr_s0" / "per_episode.json").read_text())
    assert [len(r["return"]) for r in episodes] == [2, 2]  # eval_envs robots x 1 episode
    reset = json.loads(
        (tmp_path / "results" / "ppo_rnn_concat_reset_rr_s0" / "summary.json").read_text()
    )
    assert reset["train_config"]["model"]["rl2_carry_hidden"] is False
    # Second invocation: nothing to do.
    assert [state for _, _, state in c.plan()] == ["done", "done"]
    assert c.run() == []
    # Tables come from the committed summaries alone: delete the scratch runs first.
    import shutil

    shutil.rmtree(tmp_path / "runs")
    (table,) = c.tables()
    text = table.read_text()
    assert "PPO-Concat, GRU reset per episode" in text and "| 1.0 |" in text
    assert "2 of 2 runs finished" in text
    assert "Thesis, Table 4.6" in text and "| 0.1 | 6.27 ± 2.12 |" in text  # beside ours
    assert (table.parent / "learning_curves.png").stat().st_size > 0


def test_a_changed_evaluation_size_re_evaluates_finished_runs(tmp_path):
    c = _campaign(tmp_path, algos=("ppo",))
    c.run()
    c.experiments = [dataclasses.replace(e, eval_envs=3) for e in c.experiments]
    assert [state for _, _, state in c.plan()] == ["evaluate"]
    assert c.run(max_runs=0) == ["ppo_rr_s0"]  # no training, only the evaluation
    episodes = json.loads((tmp_path / "results" / "ppo_rr_s0" / "per_episode.json").read_text())
    assert [len(r["return"]) for r in episodes] == [3, 3]
    summary = json.loads((tmp_path / "results" / "ppo_rr_s0" / "summary.json").read_text())
    assert summary["eval_envs"] == 3 and summary["iterations"] == 2


def _partial_concat_run(tmp_path, iterations=1):
    """A campaign whose one run (3 iterations) was stopped after `iterations`."""
    c = _campaign(tmp_path, algos=("ppo-rnn-concat",), steps=3 * PER_ITERATION)
    (spec,) = c.experiments[0].runs
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY_TRAIN))
    train.main(["--algo", "ppo-rnn-concat", "--friction", "RR", "--seed", "0", "--actuator",
                "ideal_pd", "--config",
                str(cfg), "--iterations", str(iterations), "--out",
                str(tmp_path / "runs" / spec.name), "--no-progress"])  # fmt: skip
    return c, spec


def test_campaign_resumes_a_partial_run_to_its_budget(tmp_path):
    c, spec = _partial_concat_run(tmp_path)
    assert [state for _, _, state in c.plan()] == ["resume"]
    c.run()
    summary = json.loads((tmp_path / "results" / spec.name / "summary.json").read_text())
    assert summary["iterations"] == 3


def test_a_parked_run_resumes_on_a_machine_without_its_run_directory(tmp_path):
    import shutil

    c, spec = _partial_concat_run(tmp_path, iterations=2)
    curve = tmp_path / "runs" / spec.name / "progress.csv"
    # A row logged after the last save (hard kill): parking must not carry it over.
    rows = curve.read_text().splitlines()
    curve.write_text("\n".join([*rows, rows[-1].replace("2,", "3,", 1)]) + "\n")
    (parked,) = c.park_stopped()
    assert parked == tmp_path / "in_progress" / spec.name
    parked_rows = (parked / "progress.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in parked_rows[1:]] == ["1", "2"]
    shutil.rmtree(tmp_path / "runs")  # the fresh clone: only committed files
    assert [state for _, _, state in c.plan()] == ["resume"]
    assert c.checkpoint(spec) == parked / "checkpoints" / "last.pt"
    assert c.run(max_runs=0) == []  # a run it does not train is not restored into runs/
    assert not (tmp_path / "runs" / spec.name).exists()
    assert c.run() == [spec.name]
    summary = json.loads((tmp_path / "results" / spec.name / "summary.json").read_text())
    assert summary["iterations"] == 3 and summary["env_steps"] == 3 * PER_ITERATION
    curve_rows = (tmp_path / "results" / spec.name / "curve.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in curve_rows[1:]] == ["1", "2", "3"]  # one row per iteration
    assert "--resume" in (tmp_path / "runs" / f"{spec.name}.log").read_text()  # not restarted
    assert not parked.exists()  # the summary replaced the parked copy
    assert c.park_stopped() == []  # nothing stopped any more


def test_parking_refuses_a_run_directory_holding_another_run(tmp_path):
    c, spec = _partial_concat_run(tmp_path)
    other = dataclasses.replace(spec, seed=1)
    (tmp_path / "runs" / spec.name).rename(tmp_path / "runs" / other.name)
    with pytest.raises(RuntimeError, match="move that run directory away"):
        c.park(other)


def test_campaign_refuses_a_run_directory_holding_another_run(tmp_path):
    c = _campaign(tmp_path, algos=("ppo",))
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY_TRAIN))
    train.main(["--algo", "ppo-rnn-concat", "--friction", "RR", "--seed", "0", "--actuator",
                "ideal_pd", "--config",
                str(cfg), "--iterations", "1", "--out", str(tmp_path / "runs" / "ppo_rr_s0"),
                "--no-progress"])  # fmt: skip
    with pytest.raises(RuntimeError, match="move that run directory away"):
        c.plan()


def _continued_campaign(tmp_path, long_seeds=(0,)):
    """tiny (2 iterations, seed 0) and tiny_long, which continues it to 3 iterations."""
    cfg = {
        "defaults": {"steps": 2 * PER_ITERATION, "max_minutes": 10.0, "eval_envs": 2,
                     "test": ["1.0"], "config": TINY_TRAIN, "train": "RR", "algos": ["ppo"]},
        "experiments": [
            {"name": "tiny", "thesis_table": "4.3", "seeds": [0]},
            {"name": "tiny_long", "thesis_table": "4.3", "seeds": list(long_seeds),
             "continues": "tiny", "run_tag": "long", "steps": 3 * PER_ITERATION},
        ],
    }  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return Campaign(
        load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs"
    )


def test_a_continuing_experiment_resumes_the_shorter_runs_final_checkpoint(tmp_path):
    import shutil

    c = _continued_campaign(tmp_path, long_seeds=(0, 1))
    plan = [(s.name, state) for _, s, state in c.plan()]
    assert plan == [
        ("ppo_rr_s0", "start"),
        ("ppo_rr_long_s0", "wait"),
        ("ppo_rr_long_s1", "start"),
    ]
    # Alone, the continuation waits for its base instead of training those samples again.
    assert c.run(only=["tiny_long"], max_runs=1) == ["ppo_rr_long_s1"]  # s1 has no base
    assert c.run(only=["tiny"]) == ["ppo_rr_s0"]
    final = tmp_path / "results" / "ppo_rr_s0" / "final"
    assert (final / "checkpoints" / "last.pt").is_file()  # kept: tiny_long continues it
    shutil.rmtree(tmp_path / "runs")  # a fresh clone: only committed files
    (long_s0, long_s1) = c.experiments[1].runs
    assert c.source(long_s0) == "from ppo_rr_s0" and c.source(long_s1) == ""  # s1: no base
    assert [state for _, _, state in c.plan(["tiny_long"])] == ["resume", "done"]
    assert c.run(only=["tiny_long"]) == ["ppo_rr_long_s0"]
    log = (tmp_path / "runs" / "ppo_rr_long_s0.log").read_text()
    assert "--resume" in log and "--seed" not in log  # went on from iteration 2, no restart
    summary = json.loads((tmp_path / "results" / "ppo_rr_long_s0" / "summary.json").read_text())
    assert summary["iterations"] == 3 and summary["env_steps"] == 3 * PER_ITERATION
    assert "continued from ppo_rr_s0 at iteration 2" in summary["command"]
    curve = (tmp_path / "results" / "ppo_rr_long_s0" / "curve.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in curve[1:]] == ["1", "2", "3"]  # the base's rows included
    assert (
        json.loads((tmp_path / "results" / "ppo_rr_long_s1" / "summary.json").read_text())[
            "iterations"
        ]
        == 3
    )  # trained from the start
    assert not (tmp_path / "results" / "ppo_rr_long_s0" / "final").exists()  # nobody continues it
    table = next(p for p in c.tables() if p.parent.name == "tiny_long").read_text()
    assert "~120 min per seed" in table  # the thesis's FI 0.1 wall-clock, not the 40 min of RR


def test_parking_keeps_the_final_checkpoint_of_a_finished_run_that_is_continued(tmp_path):
    import shutil

    c = _continued_campaign(tmp_path)
    c.run(only=["tiny"])
    final = tmp_path / "results" / "ppo_rr_s0" / "final"
    shutil.rmtree(final)  # e.g. summarized before its continuation was planned
    assert c.park_stopped() == [final]
    assert (final / "checkpoints" / "last.pt").is_file() and (final / "progress.csv").is_file()
    assert c.park_stopped() == []  # kept once


def test_an_experiment_with_keep_final_commits_its_finished_runs_checkpoints(tmp_path):
    cfg = {
        "experiments": [{"name": "tiny", "train": "RR", "algos": ["ppo"], "seeds": [0],
                         "steps": PER_ITERATION, "max_minutes": 10.0, "eval_envs": 2,
                         "test": ["1.0"], "config": TINY_TRAIN, "keep_final": True}],
    }  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    c = Campaign(load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    assert c.run() == ["ppo_rr_s0"]
    final = tmp_path / "results" / "ppo_rr_s0" / "final"
    assert (final / "checkpoints" / "last.pt").is_file() and (final / "progress.csv").is_file()
    assert c.park_stopped() == []  # kept once, by the run itself


def test_re_evaluation_replaces_every_episode_from_the_kept_final_checkpoint(tmp_path):
    import shutil

    cfg = {
        "experiments": [{"name": "tiny", "train": "RR", "algos": ["ppo", "ppo-rnn-concat"],
                         "seeds": [0], "steps": PER_ITERATION, "max_minutes": 10.0,
                         "eval_envs": 2, "test": ["1.0"], "config": TINY_TRAIN}],
    }  # fmt: skip
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    c = Campaign(load_campaign(path), tmp_path / "runs", tmp_path / "results", tmp_path / "docs")
    c.keeps_final = {"ppo_rr_s0"}  # the Concat run keeps no checkpoint once runs/ is gone
    assert c.run() == ["ppo_rr_s0", "ppo_rnn_concat_rr_s0"]
    shutil.rmtree(tmp_path / "runs")  # a fresh clone: only results/ is there
    episodes = tmp_path / "results" / "ppo_rr_s0" / "per_episode.json"
    stale = json.loads(episodes.read_text())
    stale[0]["return"] = [1e6, 1e6]  # what an older evaluation code scored
    episodes.write_text(json.dumps(stale))
    assert c.re_evaluate() == ["ppo_rr_s0"]  # the Concat run is skipped, with a message
    (fresh,) = json.loads(episodes.read_text())
    assert fresh["test"] == "1.0" and len(fresh["return"]) == 2 and max(fresh["return"]) < 1e3
    summary = json.loads((tmp_path / "results" / "ppo_rr_s0" / "summary.json").read_text())
    assert summary["evaluation"]["1.0"]["return"] == pytest.approx(
        sum(fresh["return"]) / 2, abs=1e-4
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"continues": "nothing"}, "no earlier experiment"),
        ({"run_tag": ""}, "needs a run_tag"),
        ({"steps": 2}, "steps must exceed"),
        ({"train": "RI"}, "must train on what"),
        ({"config": {"env": {"nthread": 2}}}, "config must equal"),
    ],
)
def test_bad_continuations_are_refused_with_the_reason(tmp_path, change, message):
    base = {"name": "a", "train": "RR", "algos": ["ppo"], "seeds": [0], "steps": 2,
            "max_minutes": 1, "eval_envs": 1, "test": ["RR"]}  # fmt: skip
    path = tmp_path / "c.yaml"
    cont = {**base, "name": "b", "continues": "a", "run_tag": "long", "steps": 4, **change}
    path.write_text(yaml.safe_dump({"experiments": [base, cont]}))
    with pytest.raises(ValueError, match=message):
        load_campaign(path)


def test_training_progress_is_the_median_of_the_iterations_up_to_each_quarter(tmp_path):
    def curve(name, iterations, returns):
        path = tmp_path / f"{name}.csv"
        rows = ["iteration,env_steps,episode_return,fall_rate"]
        rows += [f"{i},{i * 10},{r},{0.5 if i <= 2 else 0.0}" for i, r in zip(iterations, returns)]
        path.write_text("\n".join(rows) + "\n")
        return path

    full = curve("full", range(1, 9), [1, 2, 100, 4, 5, "", 7, 9])  # an empty cell: no episode
    half = curve("half", range(1, 5), [1, 2, 3, 4])  # stopped at half the budget
    text = training_progress_md({"A s0": full, "B s0": half}, budget=80, name="x", window=3)
    rows = [line for line in text.splitlines() if line.startswith("| 0.0")]
    assert rows[0] == "| 0.0 M (it. 2) | 1.5 / 0.50 | 1.5 / 0.50 |"  # iterations 1-2
    assert rows[1] == "| 0.0 M (it. 4) | 4.0 / 0.00 | 3.0 / 0.00 |"  # 2, 100, 4: no outlier
    assert rows[3] == "| 0.0 M (it. 8) | 8.0 / 0.00 | – |"  # 7, (empty), 9; B never got there
    assert "| samples | A s0 | B s0 |" in text


def test_shipped_campaign_names_match_the_shipped_runs_and_share_the_rl2_runs():
    experiments = {e.name: e for e in load_campaign(DEFAULT_CONFIG)}
    rr = experiments["rr"]
    names = [s.name for s in rr.runs]
    assert names[:3] == ["ppo_rr_s0", "ppo_rnn_hidden_rr_s0", "ppo_rnn_concat_rr_s0"]
    assert len(rr.runs) >= 9  # >= 3 seeds x 3 algorithms
    assert len({s.steps for s in rr.runs}) == 1  # one budget per experiment
    ablation = {s.name for s in experiments["rl2_ablation"].runs}
    assert "ppo_rnn_concat_rr_s0" in ablation and "ppo_rnn_concat_reset_rr_s0" in ablation
    mixed = experiments["mixed"]
    assert mixed.test[0] == "mixed" and mixed.runs[0].name == "ppo_fi1.0_mixed_s0"
    long, fi01 = experiments["fi0.1_long"], experiments["fi0.1"]
    assert long.runs[0].steps == round(2.5 * fi01.runs[0].steps)  # the thesis's 250k vs 100k
    assert {s.base.name for s in long.runs} == {s.name for s in fi01.runs}
    mixed_long = experiments["mixed_long"]
    assert mixed_long.runs[0].steps == 2 * mixed.runs[0].steps == rr.runs[0].steps
    assert mixed_long.test == mixed.test
    assert {s.base.name for s in mixed_long.runs} == {s.name for s in mixed.runs}


def test_every_shipped_experiment_config_builds_a_valid_train_config(tmp_path):
    """A typo in campaign.yaml (e.g. a reward weight's name) fails here, not hours into a run."""
    from training.rl.train_config import build_config, model_architecture

    for experiment in load_campaign(DEFAULT_CONFIG):
        for spec in experiment.runs:
            path = tmp_path / f"{spec.name}.yaml"
            path.write_text(yaml.safe_dump(spec.overrides()))
            algo = spec.algo.removesuffix("-reset")
            cfg = build_config(model_architecture(algo), str(path), {})
            if spec.name.startswith("ppo_rnn_concat_rr_v2_gait"):
                assert cfg.env.reward_weights.as_dict()["feet_slide"] == -0.25


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"algos": ["sac"]}, "unknown algorithm"),
        ({"test": ["lava"]}, "unknown test conditions"),
        ({"train": "0.3"}, "train '0.3'"),
        ({"budget": 3}, "unknown keys"),
    ],
)
def test_bad_campaign_files_are_refused_with_the_reason(tmp_path, change, message):
    exp = {"name": "x", "train": "RR", "algos": ["ppo"], "seeds": [0], "steps": 1,
           "max_minutes": 1, "eval_envs": 1, "test": ["RR"], **change}  # fmt: skip
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"experiments": [exp]}))
    with pytest.raises(ValueError, match=message):
        load_campaign(path)


def _processes_mentioning(text):
    from pathlib import Path

    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text in cmdline.read_bytes().decode(errors="replace"):
                pids.append(int(cmdline.parent.name))
        except OSError:
            continue
    return pids


def test_sigterm_to_the_driver_stops_its_training_process_with_a_checkpoint(tmp_path):
    """`kill <campaign pid>` (or a scheduler's SIGTERM) must not leave train.py running."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    repo = Path(__file__).resolve().parents[3]
    c = _campaign(tmp_path, algos=("ppo",), steps=10_000 * PER_ITERATION)
    run_dir = tmp_path / "runs" / "ppo_rr_s0"
    cmd = [sys.executable, str(repo / "training" / "campaign.py"), "--config",
           str(tmp_path / "campaign.yaml"), "--runs-dir", str(c.runs_dir), "--results-dir",
           str(c.results_dir), "--tables-dir", str(c.tables_dir)]  # fmt: skip
    driver = subprocess.Popen(cmd, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        progress = run_dir / "progress.csv"
        deadline = time.monotonic() + 120
        while not (progress.exists() and len(progress.read_text().splitlines()) > 2):
            assert driver.poll() is None and time.monotonic() < deadline, driver.stdout.read()
            time.sleep(0.5)
        driver.send_signal(signal.SIGTERM)
        out = driver.communicate(timeout=120)[0].decode()
        assert driver.returncode == 130, out
        assert "interrupted" in out
        log = (tmp_path / "runs" / "ppo_rr_s0.log").read_text()
        assert "interrupted: saving checkpoint" in log
        assert (run_dir / "checkpoints" / "last.pt").is_file()
        assert not _processes_mentioning(str(run_dir)), "train.py outlived its driver"
        assert [state for _, _, state in c.plan()] == ["resume"]
    finally:
        driver.kill()
        for pid in _processes_mentioning(str(run_dir)):
            os.kill(pid, signal.SIGKILL)
