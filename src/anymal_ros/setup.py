"""ament_python packaging: a library package (no executables), imported by every node package."""

import xml.etree.ElementTree as ET
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "anymal_ros"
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
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # what makes `colcon test` run pytest (setup.cfg)
    zip_safe=True,
    maintainer=manifest("maintainer"),
    maintainer_email=manifest("maintainer", "email"),
    description="The rclpy plumbing shared by the anymal-rl2 nodes.",
    license=manifest("license"),
)
