"""Start the four nodes as separate processes, like `ros2 launch` without the launch package.

Each node runs what `ros2 run <pkg> <exe>` would (lib/<pkg>/<exe> of a sourced colcon install,
found through the ament index), else the venv's console script, else `python -m <pkg>.node`,
with `--ros-args --params-file` the package's config YAML plus `-p name:=value` overrides.
Children get their own session, so a terminal Ctrl-C reaches only the launcher, which then
stops them in order (SIGINT, then SIGTERM, then SIGKILL) after the recorder has drained. The
environment pins ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE so parallel runs and tests
never see each other.

A launcher that dies without stopping them (SIGKILL, OOM killer) must not leave four nodes
stepping on: on Linux each child asks the kernel for SIGTERM when its parent dies
(prctl(PR_SET_PDEATHSIG) in the child before exec), and exits at once if the launcher is
already gone by then.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml

# package -> (node name, executable, config file name)
NODES: dict[str, tuple[str, str, str]] = {
    "terrain_manager": ("terrain_manager", "terrain_manager_node", "terrain_manager.yaml"),
    "actuator_net": ("actuator_net", "actuator_net_node", "actuator_net_node.yaml"),
    "rl2_controller": ("rl2_controller", "rl2_controller_node", "rl2_controller.yaml"),
    "anymal_sim": ("anymal_sim", "anymal_sim_node", "anymal_sim.yaml"),
}
# robot_description + /tf for RViz and Foxglove (anymal_sim.state_publisher): started by the ROS
# launch file (`state_publisher:=true`, the default there), not by the PyPI launcher, where no
# tf2_msgs exists and the bag gets its /tf afterwards (`anymal_slip_test --tf`).
STATE_PUBLISHER = ("anymal_sim", "anymal_state_publisher", "anymal_state_publisher.yaml")


PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
PARENT_DEATH_SIGNAL = signal.SIGTERM  # rclpy's handler turns it into a clean shutdown


def die_with_parent(parent_pid: int, cpus: set[int] | None = None) -> Callable[[], None] | None:
    """A Popen preexec_fn: the child gets PARENT_DEATH_SIGNAL when `parent_pid` dies (Linux),
    and runs on `cpus` if given (set before exec, so every thread of the child inherits it).
    """
    if not sys.platform.startswith("linux"):
        return None
    libc = ctypes.CDLL(None, use_errno=True)

    def preexec() -> None:
        libc.prctl(PR_SET_PDEATHSIG, int(PARENT_DEATH_SIGNAL), 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
        if cpus:
            os.sched_setaffinity(0, cpus)

    return preexec


CONTROLLER_PACKAGE = "rl2_controller"


def isolation_plan(available: set[int] | None = None) -> dict[str, set[int]] | None:
    """CPU sets that keep one core for the controller: {"controller": {c}, "rest": others}.

    The 50 Hz policy tick is the one deadline in the graph; on a 2-core machine the other four
    processes preempt it (wall p99 well above its CPU p99, docs/ROS.md "Tick latency"). Pinning
    the controller to the last core and everything else to the others removes that preemption,
    at the price of fewer cores for the rest (a lower real-time factor). None with < 2 cores.
    """
    if available is None:
        available = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
    if len(available) < 2:
        return None
    controller = max(available)
    return {"controller": {controller}, "rest": set(available) - {controller}}


def config_path(package: str, filename: str | None = None) -> Path:
    """The package's node YAML: source tree first, then the colcon share directory."""
    filename = filename or NODES[package][2]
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
    if isinstance(value, str):
        return format_str(value)
    return str(value)


def format_str(value: str) -> str:
    """A string that rcl's YAML parser reads back as the same string.

    "1.0" unquoted is a DOUBLE (terrain_manager's `condition` is a STRING, so the FI values
    0.0/0.1/0.5/1.0 would fail its type check), "true" a bool, "" nothing at all: anything
    YAML would not read back as itself is single-quoted (YAML doubles a quote inside).
    """
    try:
        plain = value != "" and yaml.safe_load(value) == value
    except yaml.YAMLError:
        plain = False
    return value if plain else "'" + value.replace("'", "''") + "'"


def installed_executable(package: str, exe: str) -> Path | None:
    """<prefix>/lib/<package>/<exe> of a sourced colcon install (what `ros2 run` starts)."""
    if not os.environ.get("AMENT_PREFIX_PATH"):
        return None
    try:
        from ament_index_python.packages import get_package_prefix

        script = Path(get_package_prefix(package)) / "lib" / package / exe
    except Exception:  # not in the index: the PyPI setup's console scripts
        return None
    return script if script.is_file() else None


def node_command(
    package: str, overrides: dict[str, object] | None = None, namespace: str = ""
) -> list[str]:
    """Argv that starts `package`'s node with its YAML and `overrides`, in `namespace`.

    Every node topic is relative, so a namespace (e.g. "/robot1") moves the whole robot.
    """
    _, exe, _ = NODES[package]
    script = Path(sys.executable).parent / exe
    installed = installed_executable(package, exe)
    if installed is not None:
        argv = [str(installed)]
    elif script.is_file():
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


def node_descriptions(
    overrides: dict[str, dict[str, object]] | None = None,
) -> list[dict[str, object]]:
    """The graph for `ros2 launch` (launch/slip_test.launch.py): NODES with their YAML files.

    The same source as `node_command`, so the launch file and the PyPI launcher start the same
    executables with the same parameter files; `overrides` (package -> {name: value}) become
    the dict after the YAML in `parameters`, as launch_ros expects.
    """
    out = []
    for package, (name, exe, _config) in NODES.items():
        parameters: list[object] = [str(config_path(package))]
        if overrides and overrides.get(package):
            parameters.append(dict(overrides[package]))
        out.append({"package": package, "executable": exe, "name": name, "parameters": parameters})
    return out


def state_publisher_description() -> dict[str, object]:
    """The state publisher for `ros2 launch` (its YAML from anymal_sim's config)."""
    package, exe, config = STATE_PUBLISHER
    return {"package": package, "executable": exe, "name": exe,
            "parameters": [str(config_path(package, config))]}  # fmt: skip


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
        self,
        log_dir: str | Path,
        domain_id: int,
        discovery_range: str = "LOCALHOST",
        cpu_plan: dict[str, set[int]] | None = None,
    ) -> None:
        self.cpu_plan = cpu_plan  # isolation_plan(): the controller's core, the others'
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
            preexec_fn=die_with_parent(os.getpid(), self._cpus(package)),
        )
        self.nodes.append(node)
        return node

    def _cpus(self, package: str) -> set[int] | None:
        if self.cpu_plan is None:
            return None
        return self.cpu_plan["controller" if package == CONTROLLER_PACKAGE else "rest"]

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
