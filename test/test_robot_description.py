"""The robot is described once (oval_ros/robot.py): its geometry, and no copy elsewhere.

The source checks read the product's files (no node is started): no node declares the old
per-node robot parameters or the settings memory and navigation share outside their one
helper, no core default or YAML file writes the robot's numbers again, and every node that
needs the robot declares ``robot.*``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT, flatten

from oval_ros.geometry import camera_pose_matrix, make_transform, rot_z
from oval_ros.robot import DEFAULT_ROBOT, CameraMount, RobotDescription

# The per-node copies this replaced, by their old parameter names.
OLD_NAMES = ("robot_radius", "robot_height", "camera_height", "camera_x", "camera_tilt_deg",
             "hfov_deg", "depth_min", "depth_max", "max_linear_speed", "max_angular_speed",
             "linear_accel", "angular_accel")
SHARED = ("min_share", "share_step", "rejection_factor")
# A parameter declared by name: declare(node, "name", ...) or a node's self._num("name", ...).
DECLARED = re.compile(r"(?:declare|_num)\(\s*(?:\w+\s*,\s*)?\"([a-z_.]+)\"")
# A robot quantity given a number as its default (an annotated dataclass field or argument).
ROBOT_FIELDS = ("robot_radius|robot_height|camera_height|camera_x|camera_tilt|hfov_deg|hfov"
                "|depth_min|depth_max|min_depth|max_depth")
LITERAL_DEFAULT = re.compile(rf"\b(?:{ROBOT_FIELDS})\s*:\s*[\w |.]+?\s*=\s*-?\d")
# Intrinsics from a field of view written as a number of degrees.
LITERAL_FOV = re.compile(r"from_hfov\([^()]*(?:radians|deg2rad)\(\s*\d")
NODE_MODULES = ("oval_ros/nodes/mapping_node.py", "oval_ros/nodes/memory_node.py",
                "oval_ros/nodes/navigation_node.py", "oval_ros/nodes/base_controller_node.py",
                "sim_bridge/node.py")
ONE_PLACE = {"oval_ros/robot.py", "oval_ros/node_kit/robot_params.py"}


def product_sources() -> dict[str, str]:
    """The package's, the simulator's and the benchmarks' Python, by path."""
    files = [*(ROOT / "oval_ros").rglob("*.py"), *(ROOT / "sim_bridge").rglob("*.py"),
             *(ROOT / "benchmarks").rglob("*.py")]
    return {str(f.relative_to(ROOT)): f.read_text() for f in files
            if str(f.relative_to(ROOT)) not in ONE_PLACE}


def copies(source: str) -> list[str]:
    """What in ``source`` writes the robot again: an old robot parameter declared, a robot
    quantity with a number as its default, a field of view in literal degrees."""
    found = [f"declares {n}" for n in DECLARED.findall(source) if n in OLD_NAMES]
    found += [f"literal default {m.group(0)!r}" for m in LITERAL_DEFAULT.finditer(source)]
    found += [f"literal FOV {m.group(0)!r}" for m in LITERAL_FOV.finditer(source)]
    return found


# -- robot.py -------------------------------------------------------------------------
OFF_CENTRE = RobotDescription(radius=0.2, height=0.5, camera=CameraMount(
    x=-0.06, y=0.03, height=0.244, tilt=math.radians(-15.0), yaw=math.radians(10.0)))


def base_at(x: float, y: float, yaw: float) -> np.ndarray:
    return make_transform(rot_z(yaw), np.array([x, y, 0.0]))


@pytest.mark.parametrize("tilt", [None, 0.0, math.radians(-30.0), math.radians(25.0)])
def test_base_from_camera_inverts_camera_from_base(tilt: float | None) -> None:
    t_map_base = base_at(1.5, -2.0, 2.9)
    t_map_optical = OFF_CENTRE.camera_from_base(t_map_base, tilt)
    assert np.allclose(OFF_CENTRE.base_from_camera(t_map_optical, tilt), t_map_base)


def test_an_off_centre_tilted_camera_sits_where_mounted() -> None:
    t_map_base = base_at(1.0, 2.0, math.pi / 2.0)  # facing +y
    t = OFF_CENTRE.camera_from_base(t_map_base)
    # 6 cm behind the centre (-y in the map), 3 cm left of it (-x), 0.244 m up.
    assert np.allclose(t[:3, 3], [1.0 - 0.03, 2.0 - 0.06, 0.244])
    z = t[:3, 2]  # the optical axis: 10 deg left of the heading, pitched 15 deg down
    assert math.degrees(math.atan2(z[1], z[0])) == pytest.approx(100.0)
    assert math.degrees(math.asin(z[2])) == pytest.approx(-15.0)
    # The head pitched further: the base is found where it is, level.
    look_down = OFF_CENTRE.camera_from_base(t_map_base, math.radians(-40.0))
    assert np.allclose(OFF_CENTRE.base_from_camera(look_down, math.radians(-40.0)), t_map_base)
    assert not np.allclose(OFF_CENTRE.base_from_camera(look_down), t_map_base)


@pytest.mark.parametrize("tilt_deg", [0.0, -15.0, -45.0, 20.0])
def test_base_on_floor_is_base_from_camera_in_the_plane(tilt_deg: float) -> None:
    t_map_base = base_at(-3.0, 0.5, -2.5)
    tilt = math.radians(tilt_deg)
    t = OFF_CENTRE.camera_from_base(t_map_base, tilt)
    z = t[:3, 2]
    x, y, yaw = OFF_CENTRE.base_on_floor(float(t[0, 3]), float(t[1, 3]),
                                         math.atan2(z[1], z[0]))
    assert (x, y) == pytest.approx((-3.0, 0.5))
    assert yaw == pytest.approx(-2.5)
    expected = OFF_CENTRE.base_from_camera(t, tilt)
    assert np.allclose(base_at(x, y, yaw), expected)


def test_a_centred_camera_is_the_base_bit_for_bit() -> None:
    """The simulated robot's camera is on the base's axis: its pose is the base's, exactly
    (the navigation node's percepts, hence the default mission, do not move)."""
    for heading in (math.pi, -math.pi, 0.1, -2.9):
        assert DEFAULT_ROBOT.base_on_floor(1.25, -0.75, heading) == (1.25, -0.75, heading)
    t = camera_pose_matrix(2.0, 3.0, 0.4, DEFAULT_ROBOT.camera.height, 0.0)
    assert np.allclose(DEFAULT_ROBOT.base_from_camera(t), base_at(2.0, 3.0, 0.4))


def test_descriptions_refuse_what_no_robot_is() -> None:
    with pytest.raises(ValueError):
        RobotDescription(height=0.3, camera=CameraMount(height=0.5))
    with pytest.raises(ValueError):
        CameraMount(tilt=math.pi / 2.0)
    with pytest.raises(ValueError):
        RobotDescription(radius=math.nan)


# -- one place ------------------------------------------------------------------------
def test_the_copy_finder_finds_copies() -> None:
    """The scan below would see each kind of copy (so that it can fail)."""
    bad = ('x = declare(self, "camera_height", 0.88, "m", 0.0, 3.0)\n'
           '    robot_radius: float = 0.18\n'
           'k = CameraIntrinsics.from_hfov(64, 48, math.radians(79.0))\n')
    assert len(copies(bad)) == 3, copies(bad)
    good = ('robot_radius: float = DEFAULT_ROBOT.radius\n'
            'x = declare(self, "inflation_margin", 0.0, "m", 0.0, 1.0)\n')
    assert copies(good) == []


def test_no_product_module_writes_the_robot_again() -> None:
    found = {path: c for path, source in product_sources().items() if (c := copies(source))}
    assert not found, found


def test_shared_settings_are_declared_by_one_helper() -> None:
    declaring = {path for path, source in product_sources().items()
                 if set(DECLARED.findall(source)) & set(SHARED)}
    assert declaring == {"oval_ros/node_kit/shared_params.py"}


@pytest.mark.parametrize("module", NODE_MODULES)
def test_every_node_that_needs_the_robot_declares_it(module: str) -> None:
    source = (ROOT / module).read_text()
    assert "declare_robot(" in source, module
    shares = module.endswith(("memory_node.py", "navigation_node.py"))
    assert ("declare_shared_rule(" in source) == shares, module


def test_yaml_files_hold_no_copy() -> None:
    for path in sorted((ROOT / "config").glob("*.yaml")):
        sections = yaml.safe_load(path.read_text())
        for key, section in sections.items():
            params = flatten(section["ros__parameters"])
            old = set(params) & {*OLD_NAMES, *SHARED}
            assert not old, (path.name, key, old)
            robot = {p for p in params if p.startswith("robot.")}
            # A robot is set once for every node, in the /**: section of a robot's profile
            # (a file with per-node sections too), never in a node's own defaults file.
            if robot:
                assert key == "/**" and len(sections) > 1, (path.name, key)


def test_the_real_robot_is_described_once() -> None:
    sections = yaml.safe_load(Path(ROOT / "config" / "real_robot.yaml").read_text())
    robot = flatten(sections["/**"]["ros__parameters"])
    assert robot["robot.radius"] == 0.18 and robot["robot.camera.height"] == 0.244
    # The planner's inflation (0.22 m) is the radius plus the node's own margin.
    for node in ("navigation", "mapping"):
        margin = sections[f"/**/{node}"]["ros__parameters"]["inflation_margin"]
        assert robot["robot.radius"] + margin == pytest.approx(0.22), node
