"""Node-level test helpers: an isolated ROS graph per module, real node processes, a probe.

Each test module gets its own ROS_DOMAIN_ID (derived from the pid and the module name, so two
suites running at once never meet) and localhost-only discovery. Nodes run as subprocesses
exactly as the launcher starts them; the test talks to them through a probe node spun by
rclpy's EventsExecutor in the test process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
import zlib
from collections.abc import Callable
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from anymal_bringup.launcher import node_command, ros_env  # noqa: E402


def _domain_id(module_name: str) -> int:
    return 10 + (os.getpid() * 31 + zlib.crc32(module_name.encode())) % 90


class Graph:
    """One module's ROS graph: a probe node plus the node processes the tests start."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.env = ros_env(domain_id)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        from rclpy.experimental import EventsExecutor

        self.node = rclpy.create_node(f"probe_{os.getpid()}", context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.procs: list[subprocess.Popen] = []

    def start(self, package: str, name: str, **params: object) -> subprocess.Popen:
        return self.start_in_namespace(package, name, "", **params)

    def start_in_namespace(
        self, package: str, name: str, namespace: str, **params: object
    ) -> subprocess.Popen:
        """Start `package`'s node (log: <log_dir>/<name>.log), in `namespace` if not empty."""
        log = open(self.log_dir / f"{name}.log", "wb")
        proc = subprocess.Popen(
            node_command(package, params, namespace=namespace),
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        proc.log_path = self.log_dir / f"{name}.log"  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def wait_for_topic(self, topic: str, publishers: int = 1, timeout_s: float = 60.0) -> None:
        ok = self.spin_until(lambda: self.node.count_publishers(topic) >= publishers, timeout_s)
        assert ok, f"no publisher on {topic} after {timeout_s} s\n{self.logs()}"

    def wait_for_subscriber(self, topic: str, count: int = 1, timeout_s: float = 60.0) -> None:
        ok = self.spin_until(lambda: self.node.count_subscribers(topic) >= count, timeout_s)
        assert ok, f"no subscriber on {topic} after {timeout_s} s\n{self.logs()}"

    def stop(self, proc: subprocess.Popen, timeout_s: float = 20.0) -> int:
        """SIGINT (what the launcher sends), escalate if needed; return the exit code."""
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            deadline = time.monotonic() + timeout_s
            while proc.poll() is None and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.05)
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
        return proc.returncode

    def logs(self) -> str:
        out = []
        for p in self.procs:
            path = getattr(p, "log_path", None)
            if path and path.exists():
                out.append(f"--- {path.name}\n" + path.read_text(errors="replace")[-3000:])
        return "\n".join(out)

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                self.stop(p, timeout_s=5.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope="module")
def graph(request, tmp_path_factory):
    """The module's isolated graph (ROS_DOMAIN_ID unique per module, localhost discovery)."""
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    domain = _domain_id(request.module.__name__)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    g = Graph(domain, tmp_path_factory.mktemp("ros_logs"))
    yield g
    g.close()
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="session")
def untrained_policy(tmp_path_factory) -> Path:
    from rl2_controller.policy import export_untrained_policy

    return export_untrained_policy(tmp_path_factory.mktemp("policy") / "ppo_rnn_concat")


def _run_to_exit(package: str, params: dict[str, object], timeout_s: float = 90.0):
    env = ros_env(_domain_id(f"startup-{package}"))
    proc = subprocess.run(
        node_command(package, params),
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    return proc.returncode, proc.stdout + proc.stderr


@pytest.fixture
def run_to_exit():
    """Run a node that should refuse to start; the fixture returns (exit code, output)."""
    return _run_to_exit
