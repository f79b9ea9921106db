"""ament_python packaging: colcon installs the slip test under lib/anymal_bringup (ros2 run)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "anymal_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="anymal-rl2 maintainers",
    maintainer_email="maintainers@anymal-rl2.invalid",
    description="Launcher of the node graph, slip-test scenarios, bag recording and analysis.",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "anymal_slip_test = anymal_bringup.slip_test:main",
            "anymal_analyze = anymal_bringup.analyze:main",
        ]
    },
)
