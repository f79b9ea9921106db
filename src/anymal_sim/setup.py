"""ament_python packaging: colcon installs the node under lib/anymal_sim (for ros2 run)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "anymal_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["assets/*.xml", "weights/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
        ("share/" + PACKAGE + "/assets", glob("anymal_sim/assets/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="anymal-rl2 maintainers",
    maintainer_email="maintainers@anymal-rl2.invalid",
    description=(
        "MuJoCo model of ANYmal C, batched world stepping, sensors and the simulator node."
    ),
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "anymal_sim_node = anymal_sim.node:main",
            "anymal_state_publisher = anymal_sim.state_publisher:main",
        ]
    },
)
