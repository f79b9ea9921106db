"""ament_python packaging: colcon installs the node under lib/rl2_controller (for ros2 run)."""

import os
import xml.etree.ElementTree as ET
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "rl2_controller"
HERE = Path(__file__).resolve().parent


def manifest(tag: str, attr: str | None = None) -> str:
    """One value of package.xml (its single source: maintainer, version, license)."""
    element = ET.parse(HERE / "package.xml").getroot().find(tag)
    return element.get(attr, "") if attr else (element.text or "").strip()


def policy_data_files() -> list[tuple[str, list[str]]]:
    """The shipped policies (repo's policies/) -> share/rl2_controller/policies/<name>/.

    Paths relative to this directory (colcon refuses absolute ones; setup.py runs here).
    """
    root = HERE.parent.parent / "policies"
    return [
        (
            f"share/{PACKAGE}/policies/{d.name}",
            sorted(os.path.relpath(f, HERE) for f in d.iterdir() if f.is_file()),
        )
        for d in sorted(root.iterdir())
        if d.is_dir()
    ]


setup(
    name=PACKAGE,
    version=manifest("version"),
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["assets/*.xml", "weights/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        *policy_data_files(),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # what makes `colcon test` run pytest (setup.cfg)
    zip_safe=True,
    maintainer=manifest("maintainer"),
    maintainer_email=manifest("maintainer", "email"),
    description=("RL2 policy networks, observation, checkpoints and the 50 Hz controller node."),
    license=manifest("license"),
    entry_points={"console_scripts": ["rl2_controller_node = rl2_controller.node:main"]},
)
