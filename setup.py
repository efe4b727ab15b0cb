"""ament_python package oval_ros: the OVAL core, its ROS 2 nodes and the pybullet bridge."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "oval_ros"

# One console script per executable; `ros2 run oval_ros <name>` finds <prefix>/lib/oval_ros/<name>.
EXECUTABLES = {
    "sim_bridge": "sim_bridge.node:main",
    "auto_labeller": "sim_bridge.labeller_node:main",
    "mapping": "oval_ros.nodes.mapping_node:main",
    "memory": "oval_ros.nodes.memory_node:main",
    "navigation": "oval_ros.nodes.navigation_node:main",
    "base_controller": "oval_ros.nodes.base_controller_node:main",
    "detector": "oval_ros.nodes.detector_node:main",
    "oval_mission": "oval_ros.mission.cli:main",
    "oval_benchmark": "oval_ros.benchmark.cli:main",
    "oval_goal": "oval_ros.mission.goal_client:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["oval_ros", "oval_ros.*", "sim_bridge", "sim_bridge.*"]),
    package_data={"oval_ros": ["data/*"], "sim_bridge": ["data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/dds", glob("config/dds/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="OVAL developers",
    maintainer_email="oval@example.com",
    description="Lifelong open-vocabulary object-goal navigation (OVAL) for ROS 2 Jazzy",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in EXECUTABLES.items()]},
)
