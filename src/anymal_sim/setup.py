"""ament_python packaging: colcon installs the node under lib/anymal_sim (for ros2 run)."""

import xml.etree.ElementTree as ET
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "anymal_sim"
HERE = Path(__file__).resolve().parent


def manifest(tag: str, attr: str | None = None) -> str:
    """One value of package.xml (its single source: maintainer, version, license)."""
    element = ET.parse(HERE / "package.xml").getroot().find(tag)
    return element.get(attr, "") if attr else (element.text or "").strip()


setup(
    name=PACKAGE,
    version=manifest("version"),
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["assets/*.xml", "weights/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/assets", glob("anymal_sim/assets/*.xml")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # what makes `colcon test` run pytest (setup.cfg)
    zip_safe=True,
    maintainer=manifest("maintainer"),
    maintainer_email=manifest("maintainer", "email"),
    description=(
        "MuJoCo model of ANYmal C, batched world stepping, sensors and the simulator node."
    ),
    license=manifest("license"),
    entry_points={
        "console_scripts": [
            "anymal_sim_node = anymal_sim.node:main",
            "anymal_state_publisher = anymal_sim.state_publisher:main",
        ]
    },
)
