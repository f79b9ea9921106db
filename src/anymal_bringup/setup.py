"""ament_python packaging: colcon installs the slip test under lib/anymal_bringup (ros2 run)."""

import xml.etree.ElementTree as ET
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "anymal_bringup"
HERE = Path(__file__).resolve().parent


def manifest(tag: str, attr: str | None = None) -> str:
    """One value of package.xml (its single source: maintainer, version, license)."""
    element = ET.parse(HERE / "package.xml").getroot().find(tag)
    return element.get(attr, "") if attr else (element.text or "").strip()


setup(
    name=PACKAGE,
    version=manifest("version"),
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # what makes `colcon test` run pytest (setup.cfg)
    zip_safe=True,
    maintainer=manifest("maintainer"),
    maintainer_email=manifest("maintainer", "email"),
    description="Launcher of the node graph, slip-test scenarios, bag recording and analysis.",
    license=manifest("license"),
    entry_points={
        "console_scripts": [
            "anymal_slip_test = anymal_bringup.slip_run:main",
            "anymal_analyze = anymal_bringup.analyze:main",
        ]
    },
)
