"""The ``robot.*`` parameters: :class:`oval_ros.robot.RobotDescription` declared on a node.

Every node that needs the robot's geometry, camera or limits calls :func:`declare_robot`
and nothing else: the defaults are the dataclass's (the simulated robot), a real robot sets
them once for every node in a ``/**:`` section of a parameters file. All are read-only: they
describe the hardware, which does not change while a node runs (restart the node with the
new file instead).
"""

from __future__ import annotations

import math

from rclpy.node import Node

from oval_ros.node_kit.common import declare
from oval_ros.robot import (
    DEFAULT_ROBOT,
    CameraMount,
    DepthCamera,
    MotionLimits,
    RobotDescription,
)

PREFIX = "robot."
_HARDWARE = "; read-only: it describes the hardware (restart the node to change it)"


def declare_robot(node: Node) -> RobotDescription:
    """Declare every ``robot.*`` parameter on ``node`` and return the description."""

    def num(name: str, default: float, description: str, low: float, high: float) -> float:
        return float(declare(node, PREFIX + name, float(default), description + _HARDWARE,
                             low, high, read_only=True))

    d = DEFAULT_ROBOT
    camera = CameraMount(
        x=num("camera.x", d.camera.x, "camera optical centre ahead of the base centre (m)",
              -2.0, 2.0),
        y=num("camera.y", d.camera.y, "camera optical centre left of the base centre (m)",
              -2.0, 2.0),
        height=num("camera.height", d.camera.height,
                   "camera optical centre above the floor (m)", 0.01, 3.0),
        tilt=math.radians(num("camera.tilt_deg", math.degrees(d.camera.tilt),
                              "camera pitch at rest, positive looking up (deg)", -89.0, 89.0)),
        yaw=math.radians(num("camera.yaw_deg", math.degrees(d.camera.yaw),
                             "camera heading relative to the base's x axis (deg)",
                             -180.0, 180.0)),
    )
    sensor = DepthCamera(
        width=int(declare(node, PREFIX + "sensor.width", d.sensor.width,
                          "default image width (px), until camera_info says" + _HARDWARE,
                          1, 8192, read_only=True)),
        height=int(declare(node, PREFIX + "sensor.height", d.sensor.height,
                           "default image height (px), until camera_info says" + _HARDWARE,
                           1, 8192, read_only=True)),
        hfov=math.radians(num("sensor.hfov_deg", math.degrees(d.sensor.hfov),
                              "horizontal field of view (deg)", 1.0, 170.0)),
        depth_min=num("sensor.depth_min", d.sensor.depth_min,
                      "nearest valid depth of the camera (m)", 0.0, 10.0),
        depth_max=num("sensor.depth_max", d.sensor.depth_max,
                      "farthest depth the robot trusts (m)", 0.1, 50.0),
    )
    limits = MotionLimits(
        max_linear_speed=num("limits.max_linear_speed", d.limits.max_linear_speed,
                             "fastest forward speed (m/s)", 0.01, 5.0),
        max_angular_speed=num("limits.max_angular_speed", d.limits.max_angular_speed,
                              "fastest yaw rate (rad/s)", 0.01, 10.0),
        linear_accel=num("limits.linear_accel", d.limits.linear_accel,
                         "forward acceleration limit (m/s^2)", 0.01, 20.0),
        angular_accel=num("limits.angular_accel", d.limits.angular_accel,
                          "yaw acceleration limit (rad/s^2)", 0.01, 50.0),
    )
    return RobotDescription(
        radius=num("radius", d.radius, "footprint radius of the base (m)", 0.01, 2.0),
        height=num("height", d.height, "highest point of the robot above the floor (m)",
                   0.05, 3.0),
        camera=camera, sensor=sensor, limits=limits,
    )
