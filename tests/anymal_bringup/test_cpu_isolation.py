"""--isolate-controller: the controller gets a core of its own, every other process the rest."""

import os
import subprocess
import sys

import pytest

from anymal_bringup.launcher import CONTROLLER_PACKAGE, Launcher, die_with_parent, isolation_plan

linux_only = pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="Linux affinity")


def test_the_controller_gets_the_last_cpu_and_the_others_the_rest():
    assert isolation_plan({0, 1}) == {"controller": {1}, "rest": {0}}
    assert isolation_plan({0, 2, 5}) == {"controller": {5}, "rest": {0, 2}}


def test_one_cpu_cannot_be_split():
    assert isolation_plan({3}) is None


def test_the_launcher_pins_the_controller_apart_from_the_other_nodes(tmp_path):
    plan = {"controller": {1}, "rest": {0}}
    launcher = Launcher(tmp_path, 42, cpu_plan=plan)
    assert launcher._cpus(CONTROLLER_PACKAGE) == {1}
    assert launcher._cpus("anymal_sim") == launcher._cpus("actuator_net") == {0}
    assert Launcher(tmp_path, 42)._cpus(CONTROLLER_PACKAGE) is None


@linux_only
def test_a_child_started_with_a_cpu_set_runs_only_there():
    cpu = min(os.sched_getaffinity(0))
    out = subprocess.run(
        [sys.executable, "-c", "import os; print(sorted(os.sched_getaffinity(0)))"],
        preexec_fn=die_with_parent(os.getpid(), {cpu}), capture_output=True, text=True,
        check=True,
    )  # fmt: skip
    assert out.stdout.strip() == f"[{cpu}]"
