"""ament_python build of hga_pointing.

Every node executable is a console script installed into
lib/hga_pointing/ (see setup.cfg), so that ``ros2 run hga_pointing <exe>``
works on a normal ROS 2 install; config files go to share/hga_pointing/config.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hga_pointing"

# name -> module:function.  One entry per executable; the list is the single
# description of what the package installs (the README's table mirrors it).
CONSOLE_SCRIPTS = {
    # nodes of the graph
    "mission_clock": "hga_pointing.nodes.mission_clock:main",
    "navigation": "hga_pointing.nodes.navigation:main",
    "attitude_control": "hga_pointing.nodes.attitude_control:main",
    "aps_emulator": "hga_pointing.nodes.aps_emulator:main",
    "dss14_agc": "hga_pointing.nodes.dss14_agc:main",
    "calibration": "hga_pointing.nodes.calibration:main",
    "recorder": "hga_pointing.nodes.recorder:main",
    "replay": "hga_pointing.nodes.replay:main",
    "foxglove_bridge": "hga_pointing.nodes.foxglove_bridge:main",
    # command-line tools
    "hga-campaign": "hga_pointing.cli.campaign:main",
    "hga-reduce": "hga_pointing.cli.reduce:run",
    "hga-bag": "hga_pointing.cli.bag:main",
    "hga-monitor": "hga_pointing.cli.monitor:main",
    "hga-report": "hga_pointing.cli.report:run",
    "hga-plan": "hga_pointing.cli.plan:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml") + glob("config/*.xml"))),
        (f"share/{PACKAGE}/config/foxglove", sorted(glob("config/foxglove/*.json"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="hga_pointing team",
    maintainer_email="hga-pointing@example.invalid",
    description="Mariner 10 HGA pointing calibration: node graph and estimation core",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in CONSOLE_SCRIPTS.items()],
    },
)
