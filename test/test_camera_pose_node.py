"""Process level: the installed ``camera_pose`` on odometry (50 Hz) from a probe, asked for
the poses of frames stamped between odometry samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from conftest import ROOT, Probe, Processes, executable
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import FloatArray, base_pose_matrix
from oval_ros.robot import CameraMount, RobotDescription
from oval_ros.ros_convert import matrix_to_pose, ns_to_stamp, pose_to_matrix, stamp_to_ns

CONFIG = ROOT / "config" / "camera_pose.yaml"
# A TurtleBot 4-like mount, given to the node as robot.* parameters.
ROBOT = RobotDescription(camera=CameraMount(x=-0.06, height=0.244))
ROBOT_ARGS = ["-p", f"robot.camera.x:={ROBOT.camera.x}",
              "-p", f"robot.camera.height:={ROBOT.camera.height}"]
ODOM_PERIOD = 0.02
# Frame stamps after the newest odometry stamp (s): some between two samples, some past
# the newest, which wait for the next one.
OFFSETS = (0.010, 0.015, 0.020, 0.025, 0.030)
FRAMES = 15


def trajectory(t: float) -> FloatArray:
    """The base in odom at ``t`` s: a straight drive while turning, through yaw = +-pi."""
    return base_pose_matrix(0.3 * t, 0.1 * t, math.pi - 0.5 + 1.0 * t)


class Robot:
    """The probe as an odometry driver (``odom`` at 50 Hz on the trajectory) and a depth
    camera's ``camera_info``; records what ``camera_pose`` publishes."""

    def __init__(self, probe: Probe) -> None:
        node = probe.node
        self.node = node
        self.pub_odom = node.create_publisher(Odometry, "odom", qos.SENSOR_PUB)
        self.pub_info = node.create_publisher(CameraInfo, "camera/camera_info",
                                              qos.SENSOR_PUB)
        self.camera: dict[int, PoseStamped] = {}
        self.base: dict[int, PoseStamped] = {}
        node.create_subscription(PoseStamped, "camera/pose",
                                 lambda m: self.camera.setdefault(stamp_to_ns(m.header.stamp), m),
                                 qos.SENSOR_SUB_RELIABLE)
        node.create_subscription(PoseStamped, "pose",
                                 lambda m: self.base.setdefault(stamp_to_ns(m.header.stamp), m),
                                 qos.SENSOR_SUB_RELIABLE)
        self.t0: int | None = None
        self.newest: int | None = None
        self.frame_id = "odom"
        node.create_timer(ODOM_PERIOD, self._tick)

    def _tick(self) -> None:
        stamp = self.node.get_clock().now().nanoseconds
        self.t0 = stamp if self.t0 is None else self.t0
        msg = Odometry(header=Header(stamp=ns_to_stamp(stamp), frame_id=self.frame_id),
                       child_frame_id="base_link")
        msg.pose.pose = matrix_to_pose(trajectory(self.seconds(stamp)))
        self.pub_odom.publish(msg)
        self.newest = stamp

    def next_tick(self, probe: Probe) -> None:
        """Spin until the next odometry message is out."""
        newest = self.newest
        assert probe.wait(lambda: self.newest != newest, 5.0)

    def seconds(self, stamp: int) -> float:
        assert self.t0 is not None
        return (stamp - self.t0) / 1e9

    def frame(self, after_newest: float) -> int:
        """Publish a camera_info stamped ``after_newest`` s after the newest odometry."""
        assert self.newest is not None
        stamp = self.newest + round(after_newest * 1e9)
        self.pub_info.publish(CameraInfo(header=Header(stamp=ns_to_stamp(stamp),
                                                       frame_id="camera_optical")))
        return stamp


def start(processes: Processes, *args: str) -> None:
    processes.start([executable("camera_pose"), "--ros-args", "--params-file", str(CONFIG),
                     *ROBOT_ARGS, *args], "camera_pose")


def test_poses_at_frame_stamps_between_odometry(processes: Processes, probe: Probe) -> None:
    start(processes)
    robot = Robot(probe)
    # Discovery is not symmetric: a frame sent as soon as the publisher sees the node may
    # be lost. Frames go until one is answered; those are left out of the comparison.
    warm_up: dict[int, int] = {}  # newest odometry stamp -> the frame sent on it

    def answered() -> bool:
        newest = robot.newest
        if (newest is not None and newest not in warm_up
                and robot.pub_info.get_subscription_count() > 0):
            warm_up[newest] = robot.frame(-0.005)
        return not robot.camera.keys().isdisjoint(warm_up.values())
    assert probe.wait(answered, 30.0), processes.log_text("camera_pose")
    sent: list[int] = []
    for i in range(FRAMES):
        robot.next_tick(probe)  # one frame per odometry tick
        sent.append(robot.frame(OFFSETS[i % len(OFFSETS)]))
    assert probe.wait(lambda: set(sent) <= robot.camera.keys() & robot.base.keys(), 10.0), \
        processes.log_text("camera_pose")
    # Exactly those stamps, each once.
    assert sorted(robot.camera.keys() - set(warm_up.values())) == sorted(sent)
    assert sorted(robot.base.keys() - set(warm_up.values())) == sorted(sent)
    for stamp in sent:
        base = trajectory(robot.seconds(stamp))
        cam = robot.camera[stamp]
        assert cam.header.frame_id == "map" and robot.base[stamp].header.frame_id == "map"
        np.testing.assert_allclose(pose_to_matrix(robot.base[stamp].pose), base, atol=1e-6)
        np.testing.assert_allclose(pose_to_matrix(cam.pose), ROBOT.camera_from_base(base),
                                   atol=1e-6)
    # The camera sits 6 cm behind the base centre, 0.244 m up (not the base's pose).
    last = pose_to_matrix(robot.camera[sent[-1]].pose)
    assert last[2, 3] == pytest.approx(0.244)

    # A frame 1.5 s beyond the odometry is refused, not extrapolated; the node keeps serving.
    far = robot.frame(1.5)
    assert not probe.wait(lambda: far in robot.camera, 1.0)
    assert probe.wait(lambda: "too_far_ahead" in processes.log_text("camera_pose"), 5.0)
    # Odometry in another frame than odom_frame is refused too.
    robot.frame_id = "map"
    assert probe.wait(lambda: "wrong_frame" in processes.log_text("camera_pose"), 5.0)
    robot.frame_id = "odom"
    robot.next_tick(probe)
    again = robot.frame(0.01)
    assert probe.wait(lambda: again in robot.camera, 5.0), processes.log_text("camera_pose")
    assert far not in robot.camera


def test_localiser_pose_corrects_the_odometry(processes: Processes, probe: Probe) -> None:
    start(processes, "-p", "source:=localisation")
    robot = Robot(probe)
    pub_fix = probe.node.create_publisher(PoseWithCovarianceStamped, "localisation_pose",
                                          qos.COMMANDS)
    # The localiser says: at each fix's stamp (an odometry instant) the base was at (4, -2)
    # facing +y. One fix and one frame per odometry tick until a pose comes back.
    t_map_base = base_pose_matrix(4.0, -2.0, math.pi / 2.0)
    fixes: dict[int, int] = {}  # fix stamp -> the frame sent with it

    def corrected() -> bool:
        newest = robot.newest
        if (newest is not None and newest not in fixes
                and robot.pub_info.get_subscription_count() > 0):
            fix = PoseWithCovarianceStamped(header=Header(stamp=ns_to_stamp(newest),
                                                          frame_id="map"))
            fix.pose.pose = matrix_to_pose(t_map_base)
            pub_fix.publish(fix)
            fixes[newest] = robot.frame(-0.005)
        return not robot.camera.keys().isdisjoint(fixes.values())
    assert probe.wait(corrected, 30.0), processes.log_text("camera_pose")
    robot.next_tick(probe)
    later = robot.frame(0.01)
    assert probe.wait(lambda: later in robot.camera and later in robot.base, 5.0), \
        processes.log_text("camera_pose")

    def explained(stamp: int) -> bool:
        """The base at ``stamp`` is the odometry there, corrected by one of the fixes."""
        base = pose_to_matrix(robot.base[stamp].pose)
        return any(np.allclose(base, t_map_base @ np.linalg.inv(trajectory(robot.seconds(s)))
                               @ trajectory(robot.seconds(stamp)), atol=1e-6) for s in fixes)
    answered = [stamp for stamp in fixes.values() if stamp in robot.base]
    assert answered and all(explained(stamp) for stamp in [*answered, later])
    np.testing.assert_allclose(pose_to_matrix(robot.camera[later].pose),
                               ROBOT.camera_from_base(pose_to_matrix(robot.base[later].pose)),
                               atol=1e-6)


def test_config_matches_declared_parameters(processes: Processes, probe: Probe) -> None:
    """config/camera_pose.yaml ships every parameter the node declares but the robot.*
    ones, which describe the robot once for every node (oval_ros/robot.py)."""
    shipped = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    processes.start([executable("camera_pose"), "--ros-args", "--params-file", str(CONFIG)],
                    "camera_pose")
    lister = probe.node.create_client(ListParameters, "/camera_pose/list_parameters")
    names = probe.call(lister, ListParameters.Request()).result.names
    declared = sorted(n for n in names if not n.startswith("robot.")
                      and n not in ("use_sim_time", "start_type_description_service"))
    assert declared == sorted(shipped), processes.log_text("camera_pose")
    getter = probe.node.create_client(GetParameters, "/camera_pose/get_parameters")
    values = probe.call(getter, GetParameters.Request(names=declared)).values
    for key, value in zip(declared, values, strict=True):
        assert parameter_value_to_python(value) == pytest.approx(shipped[key]), key
