"""Start the four nodes as separate processes, like `ros2 launch` without the launch package.

Each node runs its console script (what `ros2 run <pkg> <exe>` would find in lib/<pkg>/) or,
if that is not on PATH, `python -m <pkg>.node`, with `--ros-args --params-file` the package's
config YAML plus `-p name:=value` overrides. Children get their own session, so a terminal
Ctrl-C reaches only the launcher, which then stops them in order (SIGINT, then SIGTERM, then
SIGKILL) after the recorder has drained. The environment pins ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE so parallel runs and tests never see each other.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

# package -> (node name, executable, config file name)
NODES: dict[str, tuple[str, str, str]] = {
    "terrain_manager": ("terrain_manager", "terrain_manager_node", "terrain_manager.yaml"),
    "actuator_net": ("actuator_net", "actuator_net_node", "actuator_net_node.yaml"),
    "rl2_controller": ("rl2_controller", "rl2_controller_node", "rl2_controller.yaml"),
    "anymal_sim": ("anymal_sim", "anymal_sim_node", "anymal_sim.yaml"),
}


def config_path(package: str) -> Path:
    """The package's node YAML: source tree first, then the colcon share directory."""
    filename = NODES[package][2]
    module = __import__(package)
    source = Path(module.__file__).resolve().parent.parent / "config" / filename
    if source.is_file():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(package)) / "config" / filename
    except Exception:
        return source


def format_param(value: object) -> str:
    """A Python value as a `-p name:=value` literal (YAML syntax, as rcl parses it)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_param(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    if value == "":
        return "''"  # rcl cannot parse "name:=" with nothing after it
    return str(value)


def node_command(
    package: str, overrides: dict[str, object] | None = None, namespace: str = ""
) -> list[str]:
    """Argv that starts `package`'s node with its YAML and `overrides`, in `namespace`.

    Every node topic is relative, so a namespace (e.g. "/robot1") moves the whole robot.
    """
    _, exe, _ = NODES[package]
    script = Path(sys.executable).parent / exe
    if script.is_file():
        argv = [str(script)]
    elif shutil.which(exe):
        argv = [shutil.which(exe) or exe]
    else:
        argv = [sys.executable, "-m", f"{package}.node"]
    argv += ["--ros-args", "--params-file", str(config_path(package))]
    for name, value in (overrides or {}).items():
        argv += ["-p", f"{name}:={format_param(value)}"]
    if namespace:
        argv += ["-r", f"__ns:={namespace}"]
    return argv


def ros_env(domain_id: int, discovery_range: str = "LOCALHOST") -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery_range
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def default_domain_id() -> int:
    """A per-process domain in 10..99 (ROS_DOMAIN_ID > 101 collides with ephemeral ports)."""
    return 10 + os.getpid() % 90


@dataclass
class NodeProcess:
    package: str
    argv: list[str]
    log_path: Path
    proc: subprocess.Popen | None = None
    _log: IO[bytes] | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return NODES[self.package][0]

    def returncode(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def log_tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])


class Launcher:
    """Owns the node processes of one run.

    Args:
        log_dir: one <node>.log per process (stdout and stderr).
        domain_id: ROS_DOMAIN_ID of every child.
        discovery_range: ROS_AUTOMATIC_DISCOVERY_RANGE of every child.

    """

    def __init__(
        self, log_dir: str | Path, domain_id: int, discovery_range: str = "LOCALHOST"
    ) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = ros_env(domain_id, discovery_range)
        self.domain_id = domain_id
        self.nodes: list[NodeProcess] = []

    def start(self, package: str, overrides: dict[str, object] | None = None) -> NodeProcess:
        node = NodeProcess(
            package, node_command(package, overrides), self.log_dir / f"{package}.log"
        )
        node._log = open(node.log_path, "wb")
        node.proc = subprocess.Popen(
            node.argv,
            env=self.env,
            stdout=node._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.nodes.append(node)
        return node

    def failed(self) -> list[NodeProcess]:
        """Children that have already exited (during a run, any exit is a failure)."""
        return [n for n in self.nodes if n.returncode() is not None]

    def stop(
        self,
        packages: list[str] | None = None,
        timeout_s: float = 15.0,
        spin: object = None,
    ) -> dict[str, int | None]:
        """SIGINT the given (default: all) children, escalate on timeout; return exit codes.

        `spin` (a callable taking a timeout in s) is run while waiting, so the caller's rclpy
        node keeps draining messages while the children shut down.
        """
        targets = [n for n in self.nodes if packages is None or n.package in packages]
        for sig, wait_s in (
            (signal.SIGINT, timeout_s),
            (signal.SIGTERM, 5.0),
            (signal.SIGKILL, 5.0),
        ):
            alive = [n for n in targets if n.returncode() is None]
            if not alive:
                break
            for n in alive:
                try:
                    n.proc.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline and any(n.returncode() is None for n in alive):
                if callable(spin):
                    spin(0.05)
                else:
                    time.sleep(0.05)
        codes = {}
        for n in targets:
            codes[n.package] = n.returncode()
            if n._log is not None:
                n._log.close()
                n._log = None
        return codes
