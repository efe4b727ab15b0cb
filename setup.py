"""ament_python package oval_ros: the OVAL core, its ROS 2 nodes and the pybullet bridge."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "oval_ros"

# One console script per executable; `ros2 run oval_ros <name>` finds <prefix>/lib/oval_ros/<name>.
# Each enters through oval_ros.entry, which takes Ctrl-C over before the heavy imports.
EXECUTABLES = {name: f"oval_ros.entry:{name}" for name in (
    "sim_bridge", "auto_labeller", "mapping", "memory", "navigation", "base_controller",
    "camera_pose", "detector", "sim_detection_server",
    "oval_mission", "oval_benchmark", "oval_goal")}

setup(
    name=PACKAGE,
    version="0.1.0",
    # The product only: oval_testing (fuzzers, scenes for tests and benchmarks) stays out.
    packages=find_packages(include=["oval_ros", "oval_ros.*", "sim_bridge", "sim_bridge.*"]),
    package_data={"oval_ros": ["data/*"], "sim_bridge": ["data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/dds", glob("config/dds/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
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
