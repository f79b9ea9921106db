"""Ament packaging: valid format-3 manifests; executables install where `ros2 run` looks.

The install step is the one colcon's ament_python build runs (`setup.py ... install` with the
package's setup.cfg), into a temporary prefix; `ros2 run <pkg> <exe>` then resolves
<prefix>/lib/<pkg>/<exe> through the ament index, which is what the test does.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = {
    "anymal_sim": ["anymal_sim_node"],
    "actuator_net": ["actuator_net_node"],
    "rl2_controller": ["rl2_controller_node"],
    "terrain_manager": ["terrain_manager_node"],
    "anymal_bringup": ["anymal_slip_test", "anymal_analyze"],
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
        assert package in script.read_text()
    assert (prefix / "share" / package / "package.xml").is_file()
    configs = list((prefix / "share" / package / "config").glob("*.yaml"))
    assert configs, "node parameters YAML not installed"
