"""src/ builds as a colcon workspace (PyPI colcon) and the install finds its data by the index.

The same build `.ci/run` does (which also runs `colcon test` and a slip test from the install):
the six packages in a temporary workspace, then share/<pkg>/ holds what the nodes read and a
fresh interpreter on the install resolves the shipped policy and node configs through the
ament index, not through the source tree.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rl2_controller.deployment import DEFAULT_POLICY

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
PACKAGES = (
    "anymal_ros",
    "anymal_sim",
    "actuator_net",
    "rl2_controller",
    "terrain_manager",
    "anymal_bringup",
)
COLCON = shutil.which("colcon") or str(Path(sys.executable).parent / "colcon")
PROBE = """
import json
from anymal_bringup.launcher import NODES, config_path, node_command
from rl2_controller.deployment import default_policy_path
print(json.dumps({"policy": str(default_policy_path()),
                  "configs": [str(config_path(p)) for p in NODES],
                  "argv0": [node_command(p)[0] for p in NODES]}))
"""


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    if not Path(COLCON).is_file():
        pytest.skip("colcon is not installed (pip install -e '.[dev]')")
    ws = tmp_path_factory.mktemp("colcon_ws")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cmd = [COLCON, "--log-base", "log", "build", "--base-paths", str(REPO / "src"),
           "--build-base", "build", "--install-base", "install"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws / "install"


def test_colcon_installs_the_data_the_nodes_read_under_share(install):
    for package in PACKAGES:
        share = install / package / "share" / package
        has_config = bool(list((share / "config").glob("*.yaml")))
        assert (share / "package.xml").is_file() and (has_config or package == "anymal_ros")
        assert (share.parent / "ament_index/resource_index/packages" / package).is_file()
    policies = install / "rl2_controller" / "share" / "rl2_controller" / "policies"
    for shipped in (REPO / "policies").iterdir():
        for name in ("policy.pt", "policy.json"):
            assert (policies / shipped.name / name).is_file(), (shipped.name, name)
    launch = install / "anymal_bringup" / "share" / "anymal_bringup" / "launch"
    assert (launch / "slip_test.launch.py").is_file()


def test_the_install_resolves_policy_configs_and_executables_through_the_ament_index(install):
    site = sorted(install.glob("*/lib/python3*/site-packages"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in site)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(str(install / p) for p in PACKAGES)
    proc = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=install,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    policy = install / "rl2_controller/share/rl2_controller/policies" / DEFAULT_POLICY
    assert found["policy"] == str(policy)
    assert all(c.startswith(str(install)) for c in found["configs"]), found["configs"]
    assert all(a.startswith(str(install)) for a in found["argv0"]), found["argv0"]
