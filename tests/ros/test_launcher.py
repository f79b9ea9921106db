"""The launcher under faults: SIGKILL leaves no node behind and a repairable bag; FI quoting;
--isolate-controller pins every thread of the controller apart from the other nodes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_bringup.analyze import main as analyze_main
from anymal_bringup.launcher import Launcher, format_param, isolation_plan

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ORPHAN_LIMIT_S = 5.0


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has exited; only its reaper is missing


def _domain(name: str) -> int:
    return 10 + (os.getpid() * 31 + zlib.crc32(name.encode())) % 90


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_sigkill_of_the_launcher_leaves_no_node_running_and_a_repairable_bag(
    tmp_path, untrained_policy
):
    out = tmp_path / "run"
    cmd = [
        sys.executable, "-m", "anymal_bringup.slip_run", "--duration", "60", "--no-plot",
        "--policy", str(untrained_policy), "--actuator", "ideal_pd", "--out", str(out),
        "--domain-id", str(_domain("test_launcher_kill")), "--isolate-controller",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:  # wait until the sim is stepping
        lines.append(line)
        if "running 60 s of sim time" in line:
            break
    assert proc.poll() is None, "".join(lines)
    nodes = _children(proc.pid)
    assert len(nodes) == 4, (nodes, "".join(lines))
    plan = isolation_plan()
    if plan is not None:  # --isolate-controller: its own core for the controller, every thread
        for pid in nodes:
            is_controller = b"rl2_controller" in Path(f"/proc/{pid}/cmdline").read_bytes()
            want = plan["controller"] if is_controller else plan["rest"]
            for tid in os.listdir(f"/proc/{pid}/task"):
                assert os.sched_getaffinity(int(tid)) == want, (pid, tid, is_controller)
    time.sleep(3.0)  # a few flush intervals of recording
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    killed = time.monotonic()
    while any(_alive(p) for p in nodes) and time.monotonic() - killed < 30:
        time.sleep(0.1)
    outlived = time.monotonic() - killed
    print(f"nodes gone {outlived:.2f} s after the launcher's SIGKILL")
    survivors = [p for p in nodes if _alive(p)]
    for p in survivors:
        os.kill(p, signal.SIGKILL)
    assert not survivors and outlived < ORPHAN_LIMIT_S, (survivors, outlived)

    bag = out / "bag"
    assert not (bag / "metadata.yaml").exists()  # the writer never closed it
    analyze_main([str(bag), "--repair"])
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
    assert counts.get("/joint_states", 0) > 100, counts  # the flushed part of the run


@pytest.mark.parametrize("condition", ["0.0", "0.1", "0.5", "1.0"])
def test_format_param_keeps_numeric_looking_strings_strings(condition):
    import yaml

    assert yaml.safe_load(format_param(condition)) == condition
    for value in ("true", "off", "null", "1e3", "~", "RR", "a b", "it's", ""):
        assert yaml.safe_load(format_param(value)) == value, value
    assert format_param(1.0) == "1.0" and format_param(True) == "true"


def test_terrain_manager_starts_with_an_fi_condition_through_the_launcher(tmp_path):
    from anymal_ros.spin import spin_for

    rclpy = pytest.importorskip("rclpy")
    domain = _domain("test_launcher_fi")
    launcher = Launcher(tmp_path / "logs", domain)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("probe", context=context)
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        proc = launcher.start("terrain_manager", {"condition": "1.0", "horizon_s": 5.0})
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and node.count_publishers("/friction") < 1:
            assert proc.returncode() is None, proc.log_tail()
            spin_for(executor, 0.2)
        assert node.count_publishers("/friction") == 1, proc.log_tail()
        assert proc.returncode() is None, proc.log_tail()
    finally:
        codes = launcher.stop(timeout_s=10)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert codes["terrain_manager"] == 0, proc.log_tail()
