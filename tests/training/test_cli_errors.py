"""User errors in the training CLIs and the slip test: one line naming the problem, rc != 0.

Each case runs the real command line in a subprocess, because what the user sees (a traceback
or one line, the exit status) is decided at `if __name__ == "__main__"`, not in `main()`.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def run_cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    out = (proc.stdout + proc.stderr).strip()
    assert proc.returncode not in (0, None), out
    assert "Traceback" not in out, out
    # argparse's own errors print the usage first (its lines start with "usage:" or indent)
    lines = [x for x in out.splitlines() if not x.startswith(("usage:", " "))]
    assert len(lines) == 1, out
    out = lines[0]
    for needle in needles:
        assert needle in out, out


@pytest.mark.parametrize(
    ("yaml_text", "needles"),
    [
        ("runner: {max_minutes: .nan}", ("runner.max_minutes", "nan", "finite")),
        ("ppo: {clip_param: .inf}", ("ppo.clip_param", "inf", "finite")),
        ("runner: {num_envs: many}", ("runner.num_envs", "'many'", "integer")),
        ("runner: {num_env: 4}", ("num_env", "unknown", "num_envs")),
        ("ppo: {clip_param: -0.2}", ("ppo.clip_param", "-0.2", "> 0")),
        ("env: {friction: ice}", ("env.friction", "ice", "RR")),
        ("runner: [1, 2", ("malformed YAML",)),
        ("runner: {num_steps_per_env: 100}", ("num_steps_per_env=100", "seq_len")),
    ],
)
def test_train_config_errors_are_one_line(tmp_path, yaml_text, needles):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml_text)
    proc = run_cli(
        [str(REPO / "training/train.py"), "--config", str(cfg), "--out", str(tmp_path / "run")],
        tmp_path,
    )
    assert_one_line_error(proc, "train.py: error:", *needles)
    assert not (tmp_path / "run").exists()


def test_train_refuses_a_nan_budget_flag(tmp_path):
    proc = run_cli([str(REPO / "training/train.py"), "--max-minutes", "nan"], tmp_path)
    assert proc.returncode == 2 and "--max-minutes" in proc.stderr and "finite" in proc.stderr


@pytest.mark.parametrize(
    "tool",
    [
        "evaluate.py",
        "friction_sweep.py",
        "rl2_carryover.py",
        "experiments/hardware_gap.py",
    ],
)
def test_evaluation_tools_name_a_missing_run_in_one_line(tmp_path, tool):
    proc = run_cli([str(REPO / "training" / tool), str(tmp_path / "no_such_run")], tmp_path)
    assert_one_line_error(proc, "no_such_run")


def test_memory_probe_refuses_garbage_in_one_line(tmp_path):
    proc = run_cli([str(REPO / "training/memory_probe.py"), str(tmp_path / "nope")], tmp_path)
    assert_one_line_error(proc, "memory_probe.py: error:", "nope")
    proc = run_cli([str(REPO / "training/memory_probe.py"), "x", "--seconds", "-5"], tmp_path)
    assert proc.returncode == 2 and "--seconds" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    ("yaml_text", "needles"),
    [
        ("experiments: 5", ("list of experiments",)),
        ("experiments: [{name: x}]", ("lacks the key",)),
        (
            "defaults: {seeds: [0], steps: 10, max_minutes: .nan, eval_envs: 2, test: [RR]}\n"
            "experiments: [{name: x, train: RR, algos: [ppo]}]",
            ("max_minutes", "nan"),
        ),
        ("a: [", ("malformed YAML",)),
    ],
)
def test_campaign_config_errors_are_one_line(tmp_path, yaml_text, needles):
    cfg = tmp_path / "campaign.yaml"
    cfg.write_text(yaml_text)
    proc = run_cli([str(REPO / "training/campaign.py"), "--config", str(cfg), "--list"], tmp_path)
    assert_one_line_error(proc, "[campaign] error:", *needles)


def test_campaign_list_into_a_reader_that_stops_early_is_quiet(tmp_path):
    """`campaign.py --list | head -1`: the closed pipe is not an error to print."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, str(REPO / "training/campaign.py"), "--list"]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout.readline()  # the first row, then the reader goes away
    proc.stdout.close()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and b"error" not in err, err.decode()


@pytest.mark.parametrize(
    ("args", "scenario", "needles"),
    [
        (["--duration", "-5"], None, ("duration_s", "-5")),
        (["--friction", "bogus"], None, ("bogus", "RR")),
        ([], "cmd_vel: 5\n", ("cmd_vel",)),
        ([], "duration_s: long\n", ("duration_s", "'long'")),
        ([], "cmd_vel: [[0, a, 0, 0]]\n", ("cmd_vel",)),
        ([], "friction: RI\n  seed: [\n", ("malformed YAML",)),
    ],
)
def test_slip_test_scenario_errors_are_one_line(tmp_path, args, scenario, needles):
    if scenario is not None:
        (tmp_path / "s.yaml").write_text(scenario)
        args = [*args, "--scenario", str(tmp_path / "s.yaml")]
    proc = run_cli(
        ["-m", "anymal_bringup.slip_run", *args, "--out", str(tmp_path / "out")], tmp_path
    )
    assert_one_line_error(proc, "anymal_slip_test: error:", *needles)


def test_evaluation_errors_about_the_policy_are_one_line(tmp_path):
    from rl2_controller.policy import export_untrained_policy

    pol = export_untrained_policy(tmp_path / "pol", "ppo")
    proc = run_cli(
        [str(REPO / "training/evaluate.py"), str(pol), "--height-scan", "flat", "--envs", "1"],
        tmp_path,
    )
    assert_one_line_error(proc, "evaluate.py: error:", "height scan")
    proc = run_cli([str(REPO / "training/memory_probe.py"), str(pol), "--num-envs", "1"], tmp_path)
    assert_one_line_error(proc, "memory_probe.py: error:", "at least 2 robots")
