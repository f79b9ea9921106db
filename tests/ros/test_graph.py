"""The whole graph: a 10 s lockstep slip test writes a complete bag; sim-to-sim agreement."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from anymal_sim import lockstep

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DURATION_S = 10.0
SCHEDULE = """schedule:
  - {time_s: 0, fi: 1.0}
  - {time_s: 3.0, fi: 0.5}
  - {time_s: 6.51, static: 0.6, dynamic: 0.3}
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory, untrained_policy):
    out = tmp_path_factory.mktemp("slip") / "run"
    schedule = out.parent / "friction.yaml"
    schedule.write_text(SCHEDULE)
    domain = 10 + (os.getpid() * 31 + zlib.crc32(b"test_graph")) % 90
    cmd = [
        sys.executable, "-m", "anymal_bringup.slip_run", "--duration", str(DURATION_S),
        "--friction", str(schedule), "--policy", str(untrained_policy), "--actuator",
        "ideal_pd", "--out", str(out), "--domain-id", str(domain), "--sim2sim", "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    return out, result, proc.stdout


def test_bag_reads_back_with_every_topic_and_the_expected_counts(run):
    out, result, _ = run
    steps = round(DURATION_S / 0.005)
    expected = {
        "/joint_states": steps + 1, "/imu": steps + 1, "/odom": steps + 1,
        "/contacts": steps + 1, "/joint_torques": steps + 1, "/clock": steps // 4 + 1,
        "/joint_targets": steps // 4 + 1, "/rl2_controller/hidden_state": steps // 4 + 1,
        "/friction": 3, "/cmd_vel": 3,  # default schedule: 0, 1 and 10 s (sent 0.5 s ahead)
    }  # fmt: skip
    with AnyReader([out / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        types = {c.topic: c.msgtype for c in r.connections}
        for conn, _, raw in r.messages(connections=[c for c in r.connections]):
            r.deserialize(raw, conn.msgtype)  # every message decodes
    for topic, n in expected.items():
        assert counts.get(topic) == n, (topic, counts)
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/odom"] == "nav_msgs/msg/Odometry" and types["/imu"] == "sensor_msgs/msg/Imu"
    assert types["/anymal_sim/reset_event"] == "std_msgs/msg/Header"
    assert (out / "bag" / "metadata.yaml").exists() and list((out / "bag").glob("*.mcap"))
    assert result["published"] == result["recorded"] and not result["missing"]
    assert result["status"] == "completed" and (out / "slip_test.png").stat().st_size > 10_000


def test_sim_friction_follows_the_terrain_manager_schedule(run):
    _, result, _ = run
    segments = result["summary"]["segments"]
    starts = [s["start_s"] for s in segments]
    # 6.51 s is off the policy grid: the sim applies it at the next boundary, 6.52 s.
    assert starts == [0.0, 3.0, 6.52]
    assert [s["mujoco_mu"] for s in segments] == [1.0, 0.5, 0.3]
    assert all(s["foot_slip_m"] is not None and s["return"] is not None for s in segments)
    assert segments[1]["friction_change"]
    assert segments[1]["recovery_time_s"] is None or segments[1]["recovery_time_s"] >= 0


def test_lockstep_run_kept_the_schedule_and_matches_the_training_env(run):
    out, result, _ = run
    deviations = result["lockstep_deviations"]
    stats = {p.stem: json.loads(p.read_text()) for p in (out / "stats").glob("*.json")}
    from_files = {k: stats[k.split(".")[0]]["counters"][k.split(".")[1]] for k in deviations}
    assert deviations == from_files and len(deviations) == 8
    # No timeout, safe step or late schedule item in any node: every step got its input in time.
    assert not any(deviations.values()), deviations
    s2s = result["sim2sim"]
    assert s2s["gap_pct"] <= 2.0, (s2s, deviations)
    assert s2s["ros_falls"] == s2s["env_falls"], (s2s, deviations)
    if s2s["ros_falls"] == 0:  # no fall: the trajectory is the same to the bit
        np.testing.assert_allclose(
            s2s["ros_final_base_pos_w"], s2s["env_final_base_pos_w"], err_msg=str(deviations)
        )


def test_analyze_cli_reproduces_the_summary(run):
    out, result, _ = run
    proc = subprocess.run(
        [sys.executable, "-m", "anymal_bringup.analyze", str(out / "bag"), "--json",
         str(out / "again.json")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    again = json.loads(Path(out / "again.json").read_text())
    assert again["return"] == pytest.approx(result["summary"]["return"], rel=1e-12)
    assert again["segments"] == result["summary"]["segments"]
    assert lockstep.seconds_to_ns(again["sim_s"]) == lockstep.seconds_to_ns(DURATION_S)


def test_realtime_mode_paces_on_the_wall_clock_and_records_everything(tmp_path, untrained_policy):
    domain = 10 + (os.getpid() * 31 + zlib.crc32(b"test_graph_rt")) % 90
    cmd = [
        sys.executable, "-m", "anymal_bringup.slip_run", "--duration", "2", "--mode", "realtime",
        "--rtf", "0.5", "--policy", str(untrained_policy), "--actuator", "ideal_pd", "--out",
        str(tmp_path / "rt"), "--domain-id", str(domain), "--json", "--no-plot",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["published"] == result["recorded"]
    assert 0.1 < result["real_time_factor"] < 0.55  # never faster than asked
    assert result["recorded"]["/joint_states"] == 401


def test_ctrl_c_stops_the_nodes_and_finalizes_the_bag(tmp_path, untrained_policy):
    import signal
    import time

    domain = 10 + (os.getpid() * 31 + zlib.crc32(b"test_graph_sigint")) % 90
    out = tmp_path / "interrupted"
    cmd = [
        sys.executable, "-m", "anymal_bringup.slip_run", "--duration", "60", "--policy",
        str(untrained_policy), "--actuator", "ideal_pd", "--out", str(out), "--domain-id",
        str(domain), "--json", "--no-plot",
    ]  # fmt: skip
    log = tmp_path / "slip.txt"
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and "t =   5" not in log.read_text():
            assert proc.poll() is None, log.read_text()[-3000:]
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=120) == 130, log.read_text()[-3000:]
    result = json.loads(log.read_text().strip().splitlines()[-1])
    assert result["status"] == "interrupted" and result["published"] == result["recorded"]
    assert 5.0 <= result["summary"]["sim_s"] < 60.0
    assert (out / "bag" / "metadata.yaml").exists()
    for node_log in (out / "logs").glob("*.log"):
        text = node_log.read_text()
        assert "Traceback" not in text and "FATAL" not in text, (node_log.name, text[-2000:])
    assert all(code == 0 for code in result["exit_codes"].values()), result["exit_codes"]
