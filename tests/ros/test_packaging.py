"""Ament packaging: valid format-3 manifests; executables install where `ros2 run` looks.

The install step is the one colcon's ament_python build runs (`setup.py ... install` with the
package's setup.cfg), into a temporary prefix; `ros2 run <pkg> <exe>` then resolves
<prefix>/lib/<pkg>/<exe> through the ament index, which is what the test does.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = {
    "anymal_ros": [],  # the shared plumbing: a library, no executables
    "anymal_sim": ["anymal_sim_node"],
    "actuator_net": ["actuator_net_node"],
    "rl2_controller": ["rl2_controller_node"],
    "terrain_manager": ["terrain_manager_node"],
    "anymal_bringup": ["anymal_slip_test", "anymal_analyze"],
}
# Python module -> rosdep key, for the non-ROS imports (pip keys where the project pins a PyPI
# version that the distro's package would not match: torch 2.13 CPU, mujoco 4.0.1, rosbags).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "torch": "python3-pytorch-pip",
    "mujoco": "python3-mujoco-pip",
    "rosbags": "python3-rosbags-pip",
    "PIL": "python3-pil",
    "numba": "python3-numba",
}
ROS_MODULE = re.compile(
    r"(rclpy|launch|launch_ros|ament_index_python|\w+_(msgs|srvs|interfaces))$"
)
# Imports a package may make without declaring them, and why.
UNDECLARED = {
    # --sim2sim only; not a ROS package: refused with a clear message on a colcon install
    ("anymal_bringup", "training"),
    # optional extras ([video], [onnx]), imported lazily; a missing one is a one-line error
    ("anymal_bringup", "imageio_ffmpeg"),
    ("rl2_controller", "onnx"),
    ("rl2_controller", "onnxruntime"),
    ("anymal_sim", "mujoco_warp"),  # [gpu]: the Warp backend (warp_world.py), imported lazily
    ("anymal_sim", "warp"),
    # array_namespace / warp_world: only when handed torch tensors (the device-resident training
    # env); every node passes numpy, so a ROS install never imports it from anymal_sim
    ("anymal_sim", "torch"),
}


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_package_xml_is_valid_format_3(package):
    root = ET.parse(REPO / "src" / package / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == package
    assert re.fullmatch(r"\d+\.\d+\.\d+", root.findtext("version") or "")
    for tag in ("description", "license"):
        assert (root.findtext(tag) or "").strip(), tag
    maintainer = root.find("maintainer")
    assert maintainer is not None and "@" in maintainer.get("email", "")
    assert root.find("export/build_type").text == "ament_python"
    allowed = {"name", "version", "description", "maintainer", "license", "url", "author",
               "depend", "exec_depend", "build_depend", "test_depend", "buildtool_depend",
               "build_export_depend", "export", "doc_depend", "member_of_group"}  # fmt: skip
    assert {child.tag for child in root} <= allowed
    depends = {e.text for e in root if e.tag.endswith("depend")}
    assert "rclpy" in depends
    assert (REPO / "src" / package / "resource" / package).exists()


def _imports(package: str) -> set[str]:
    """Top-level modules imported anywhere in the package (lazy imports included)."""
    src = REPO / "src" / package
    files = [*(src / package).rglob("*.py"), *(src / "launch").glob("*.py")]
    names = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {package}


def _depends(package: str) -> set[str]:
    root = ET.parse(REPO / "src" / package / "package.xml").getroot()
    return {e.text for e in root if e.tag in ("depend", "exec_depend")}


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_declared_dependencies_cover_every_import(package):
    declared, missing = _depends(package), []
    for module in sorted(_imports(package)):
        if (package, module) in UNDECLARED:
            continue
        if module in PACKAGES or ROS_MODULE.match(module):
            key = module
        else:
            key = ROSDEP_KEYS.get(module, f"<no rosdep key for {module}>")
        if key not in declared:
            missing.append(f"{module} -> {key}")
    assert not missing, f"{package}/package.xml lacks: {missing}"


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_every_package_declares_diagnostics_and_a_real_maintainer(package):
    root = ET.parse(REPO / "src" / package / "package.xml").getroot()
    assert "diagnostic_msgs" in _depends(package)  # /diagnostics from every node
    email = root.find("maintainer").get("email")
    assert re.fullmatch(r"[\w.+-]+@[\w-]+(\.[\w-]+)+", email), email
    assert not re.search(r"example\.(com|org)|\.invalid$|localhost|todo", email, re.I), email
    assert "ament_xmllint" in {e.text for e in root if e.tag == "test_depend"}


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_executables_install_under_lib_package_like_colcon(package, tmp_path):
    src = REPO / "src" / package
    cfg = (src / "setup.cfg").read_text()
    assert f"install_scripts=$base/lib/{package}" in cfg.replace(" ", "")
    prefix, egg = tmp_path / "install", tmp_path / "egg"
    egg.mkdir()
    build, record = str(tmp_path / "build"), str(tmp_path / "record.txt")
    cmd = [sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(egg), "build",
           "--build-base", build, "install", "--prefix", str(prefix), "--record", record,
           "--single-version-externally-managed"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=src, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    from ament_index_python.packages import get_package_prefix

    env_before = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = str(prefix)
    try:
        found = Path(get_package_prefix(package))  # the lookup `ros2 run` performs
    finally:
        if env_before is None:
            os.environ.pop("AMENT_PREFIX_PATH")
        else:
            os.environ["AMENT_PREFIX_PATH"] = env_before
    assert found == prefix
    for exe in PACKAGES[package]:
        script = prefix / "lib" / package / exe
        assert script.is_file() and os.access(script, os.X_OK), exe
        text = script.read_text()  # setuptools < 80 names the distribution, >= 80 the module
        assert package in text or package.replace("_", "-") in text
    assert (prefix / "share" / package / "package.xml").is_file()
    configs = list((prefix / "share" / package / "config").glob("*.yaml"))
    assert configs or not PACKAGES[package], "node parameters YAML not installed"
    for relative in SHARED_DATA.get(package, ()):
        assert (prefix / "share" / package / relative).is_file(), relative


SHARED_DATA = {  # data the nodes read, found through the ament index on an install
    "rl2_controller": [
        f"policies/{d.name}/{f}"
        for d in (REPO / "policies").iterdir()
        if d.is_dir()
        for f in ("policy.pt", "policy.json")
    ],
    "anymal_bringup": ["launch/slip_test.launch.py", "config/slip_test_ri.yaml"],
    "anymal_sim": ["assets/anymal_c.xml"],
}
