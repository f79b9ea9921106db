"""ament_python packaging: colcon installs the node under lib/rl2_controller (for ros2 run)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "rl2_controller"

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
    description=("RL2 policy networks, observation, checkpoints and the 50 Hz controller node."),
    license="BSD-3-Clause",
    entry_points={"console_scripts": ["rl2_controller_node = rl2_controller.node:main"]},
)
