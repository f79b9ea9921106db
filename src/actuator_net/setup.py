"""ament_python packaging: colcon installs the node under lib/actuator_net (for ros2 run)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "actuator_net"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["assets/*.xml", "weights/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="anymal-rl2 maintainers",
    maintainer_email="maintainers@anymal-rl2.invalid",
    description=("ANYdrive actuator models (ground-truth SEA, ideal PD, learned net) and node."),
    license="BSD-3-Clause",
    entry_points={"console_scripts": ["actuator_net_node = actuator_net.node:main"]},
)
