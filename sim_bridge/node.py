"""``sim_bridge`` node: the pybullet world as a robot's sensors, plus evaluation services.

Publishes, with one stamp per frame (sim time, also on /clock): colour (rgb8), depth (32FC1
metres, REP 118), camera_info, the instance-segmentation image (32SC1), the camera's optical
pose and the robot's base pose in ``map``. ``sim/reset`` loads a world or an episode and
``evaluation/evaluate_stop`` gives the evaluator ground truth, in both modes.

``mode`` (read-only) picks how the robot moves:

- ``stepped`` (default; reproducible, what the benchmarks use): the ``sim/step`` service
  applies one discrete action and publishes one frame; sim time advances ``step_duration``
  per action. TF map -> base_link -> camera when tf2_msgs is available (a real Jazzy install).
- ``cmd_vel``: a real robot driver. ``cmd_vel`` (geometry_msgs/Twist: linear.x, angular.z;
  the other components are ignored, a unicycle base) is integrated at ``physics_rate`` on a
  wall-clock timer with the stepped mode's collision model (the robot stops at an obstacle;
  contacts are counted and logged); commands are clamped to ``max_linear`` / ``max_angular``
  and one older than ``cmd_vel_timeout`` counts as zero. Sim time advances one physics
  period per tick, keeping pace with the wall clock (/clock every tick); a stall longer than
  0.25 s is not replayed, so sim time then falls behind. ``odom`` (nav_msgs/Odometry,
  ``odom_frame`` -> ``base_frame``, REP 105) at ``odom_rate``; the camera streams at
  ``camera_rate``. Odometry equals the map pose exactly (odom and map frames coincide)
  unless ``odom_noise`` > 0 makes it drift (seeded by ``odom_seed``). TF map -> odom ->
  base_link and base_link -> camera when tf2_msgs is available. ``sim/step`` is refused;
  ``sim/reset`` also zeroes the velocity.

``outputs`` (read-only) picks what is published:

- ``simulator`` (default): everything above, the privileged topics included.
- ``drivers`` (cmd_vel mode only): only what a real robot's drivers publish, for a rehearsal
  that uses none of the simulator's privileges: colour, depth, camera_info, odom, /clock,
  TF odom -> base_link -> camera (no map -> odom: that is a localiser's). Depth and
  camera_info carry the capture stamp, a physics tick, as odom does; the colour image is
  stamped ``color_exposure_offset`` from it, which must fall between ticks, so it never
  shares a stamp with depth or odom (an unsynchronised RGB-D pair; its pixels are rendered
  at the capture instant), and is published ``color_delay`` of sim time after capture (a
  USB camera's transfer) from the physics timer, which never waits for it. No
  ``camera/pose``, ``pose``, ``camera/segmentation/image_raw`` or
  ``sim/segmentation_classes``: the evaluator's ground truth goes to
  ``evaluation/segmentation/image_raw`` (stamped like the colour frame, published at
  capture) and ``evaluation/segmentation_classes`` (latched), for the simulated detection
  server (``sim_detection_server``) only. A frame whose colour stamp would not be after
  sim time 0 has no colour.
"""

from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
from nav_msgs.msg import Odometry
from oval_interfaces.msg import SegmentationClasses
from oval_interfaces.srv import EvaluateStop, ExecuteAction, SimReset
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import base_pose_matrix
from oval_ros.node_kit.common import DropCounter, guard_callback, guard_service, run_node
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.runtime_params import SHARED_FRAMES, check_declared, fixed
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    ns_to_stamp,
    numpy_to_image,
)
from sim_bridge.drive import (
    MAX_BACKLOG_S,
    DelayLine,
    DriveConfig,
    FixedRateClock,
    RateDivider,
)
from sim_bridge.episodes import Episode
from sim_bridge.session import SimSession
from sim_bridge.simulator import Observation, SimConfig

try:  # tf2_msgs ships with ROS 2 Jazzy, not with the PyPI wheels.
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None


# Why each parameter is read-only: the simulator is built once, for reproducible episodes.
RENDER = "the renderer is made at start"
SESSION = "the simulation session is built with it at start"
START_WORLD = "used once at start; sim/reset loads another world"
PUBLISHED = "it decides what is published"


class SimBridge(Node):
    """Thin adapter around :class:`sim_bridge.session.SimSession`."""

    def __init__(self) -> None:
        super().__init__("sim_bridge")
        robot = declare_robot(self)
        # The rendered image size is the simulator's own (benchmarks render small images);
        # field of view, camera height, depth range and the robot's body are robot.*.
        cfg = SimConfig.for_robot(
            robot,
            width=fixed(self, "width", robot.sensor.width, "rendered image width (px; "
                        "default robot.sensor.width)", RENDER, 32, 1920),
            height=fixed(self, "height", robot.sensor.height, "rendered image height (px; "
                         "default robot.sensor.height)", RENDER, 24, 1080),
        )
        step_duration = fixed(self, "step_duration", 0.25, "stepped mode: sim time per "
                              "action (s)", SESSION, 0.001, 10.0)
        self._world_seed = fixed(self, "world_seed", 0, "world loaded at start-up", START_WORLD, 0,
                                 2**31 - 1)
        self._floor = fixed(self, "floor", 0, "floor the robot starts on", START_WORLD, 0, 16)
        self._map_frame = fixed(self, "map_frame", "map", "fixed frame (REP 105)", SHARED_FRAMES)
        self._base_frame = fixed(self, "base_frame", "base_link", "robot base frame",
                                 SHARED_FRAMES)
        self._camera_frame = fixed(self, "camera_frame", "camera_color_optical_frame",
                                   "camera optical frame (z forward, x right, y down)",
                                   SHARED_FRAMES)
        mode = fixed(self, "mode", "stepped", "how the robot moves: 'stepped' (sim/step "
                     "actions) or 'cmd_vel' (velocity commands, a real driver)", SESSION)
        if mode not in ("stepped", "cmd_vel"):
            raise ValueError(f"parameter mode must be 'stepped' or 'cmd_vel', got {mode!r}")
        physics_rate = fixed(self, "physics_rate", 50.0, "cmd_vel mode: integration rate"
                             " (Hz)", SESSION, 1.0, 1000.0)
        odom_rate = fixed(self, "odom_rate", 50.0, "cmd_vel mode: odom rate (Hz), at most"
                          " physics_rate", SESSION, 0.1, 1000.0)
        camera_rate = fixed(self, "camera_rate", 5.0, "cmd_vel mode: camera frame rate (Hz),"
                            " at most physics_rate", SESSION, 0.1, 1000.0)
        outputs = fixed(self, "outputs", "simulator", "what is published: 'simulator' "
                        "(everything, ground truth included) or 'drivers' (only what a "
                        "real robot's drivers publish; cmd_vel mode only)", PUBLISHED)
        if outputs not in ("simulator", "drivers"):
            raise ValueError("parameter outputs must be 'simulator' or 'drivers', got "
                             f"{outputs!r}")
        if outputs == "drivers" and mode != "cmd_vel":
            raise ValueError("parameter outputs 'drivers' needs mode 'cmd_vel'")
        self._drivers = outputs == "drivers"
        color_offset = fixed(self, "color_exposure_offset", -0.015, "drivers outputs: "
                             "colour stamp minus depth stamp (s; not a multiple of the "
                             "physics period)", SESSION, -0.5, 0.5)
        self._color_offset_ns = round(color_offset * 1e9)
        color_delay = fixed(self, "color_delay", 0.05, "drivers outputs: colour published "
                            "this long after capture (s of sim time)", SESSION, 0.0, 1.0)
        for name, rate in (("odom_rate", odom_rate), ("camera_rate", camera_rate)):
            if rate > physics_rate:
                raise ValueError(f"parameter {name} ({rate} Hz) exceeds physics_rate "
                                 f"({physics_rate} Hz)")
        drive = DriveConfig(
            rate=physics_rate,
            max_linear=fixed(self, "max_linear", 0.5, "cmd_vel mode: speed limit (m/s)", SESSION,
                             0.0, 5.0),
            max_angular=fixed(self, "max_angular", 1.5, "cmd_vel mode: yaw rate limit "
                              "(rad/s)", SESSION, 0.0, 10.0),
            cmd_timeout=fixed(self, "cmd_vel_timeout", 0.5, "cmd_vel mode: a command older"
                              " than this counts as zero (s)", SESSION, 0.01, 10.0),
            odom_noise=fixed(self, "odom_noise", 0.0, "cmd_vel mode: std of the relative "
                             "error of each tick's odometry (0 = exact)", SESSION, 0.0, 1.0),
            odom_seed=fixed(self, "odom_seed", 0, "cmd_vel mode: seed of the odom noise",
                            SESSION, 0, 2**31 - 1),
        )
        self._odom_frame = fixed(self, "odom_frame", "odom", "odometry frame (REP 105)",
                                 SHARED_FRAMES)
        # Depth and odom are stamped on the physics ticks: a colour stamp between two ticks
        # is never one of theirs.
        if self._drivers and self._color_offset_ns % drive.period_ns == 0:
            raise ValueError(f"parameter color_exposure_offset ({color_offset} s) must not be "
                             f"a multiple of the physics period ({drive.dt} s): colour would "
                             "share stamps with depth and odom")
        self.session = SimSession(cfg, step_duration,
                                  drive=drive if mode == "cmd_vel" else None)
        self._drops = DropCounter(self)

        self._pub_rgb = self.create_publisher(
            Image, "camera/color/image_raw", qos.SENSOR_PUB)
        self._pub_depth = self.create_publisher(
            Image, "camera/depth/image_raw", qos.SENSOR_PUB)
        # Drivers outputs: ground truth only under evaluation/, and no poses (a localiser's).
        ground_truth = "evaluation/" if self._drivers else "camera/"
        self._pub_seg = self.create_publisher(
            Image, f"{ground_truth}segmentation/image_raw", qos.SENSOR_PUB)
        self._pub_info = self.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB)
        if not self._drivers:
            self._pub_cam_pose = self.create_publisher(PoseStamped, "camera/pose",
                                                       qos.SENSOR_PUB)
            self._pub_pose = self.create_publisher(PoseStamped, "pose", qos.SENSOR_PUB)
        self._pub_classes = self.create_publisher(
            SegmentationClasses,
            "evaluation/segmentation_classes" if self._drivers else "sim/segmentation_classes",
            qos.LATCHED)
        self._pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self._pub_tf = (
            self.create_publisher(TFMessage, "/tf", qos.COMMANDS) if TFMessage else None
        )
        # Every callback behind the last-resort guard: a request or message the checks
        # below miss is answered as failed (or dropped) and counted, never a dead bridge.
        self.create_service(ExecuteAction, "sim/step",
                            guard_service(self._drops, "sim/step", self._on_step))
        if mode == "cmd_vel":
            self._setup_cmd_vel(drive, odom_rate, camera_rate)
            # Frames waiting out color_delay: one per camera period, plus those of resets.
            self._color_line = DelayLine(round(color_delay * 1e9),
                                         math.ceil(color_delay * camera_rate) + 8)
        self.create_service(SimReset, "sim/reset",
                            guard_service(self._drops, "sim/reset", self._on_reset))
        # Ground truth: for the evaluator only; no robot node calls it.
        self.create_service(EvaluateStop, "evaluation/evaluate_stop", guard_service(
            self._drops, "evaluation/evaluate_stop", self._on_evaluate))

        if fixed(self, "load_on_start", True, "load world_seed at start-up", START_WORLD):
            self.session.reset_world(self._world_seed, self._floor, None)
            self._publish_classes()
            self._publish_frame(self.session.observe())
        check_declared(self)
        self.get_logger().info(
            f"sim_bridge ready ({cfg.width}x{cfg.height}, {mode} mode); "
            f"tf {'on' if self._pub_tf else 'off'}")

    def _setup_cmd_vel(self, drive: DriveConfig, odom_rate: float, camera_rate: float) -> None:
        self._pub_odom = self.create_publisher(Odometry, "odom", qos.SENSOR_PUB)
        self.create_subscription(Twist, "cmd_vel",
                                 guard_callback(self._drops, "cmd_vel", self._on_cmd_vel),
                                 qos.VELOCITY_SUB)
        self._physics_clock = FixedRateClock(
            drive.period_ns, max(1, math.ceil(MAX_BACKLOG_S / drive.dt)))
        self._odom_divider = RateDivider(round(1e9 / odom_rate))
        self._camera_divider = RateDivider(round(1e9 / camera_rate))
        self._dropped_ticks = 0
        self.create_timer(drive.dt, guard_callback(self._drops, "physics tick", self._on_physics))

    # -- services ---------------------------------------------------------------------
    def _on_step(self, request: ExecuteAction.Request,
                 response: ExecuteAction.Response) -> ExecuteAction.Response:
        try:
            result = self.session.step(request.action)
        except (ValueError, RuntimeError) as err:
            response.success, response.message = False, str(err)
            self.get_logger().warn(f"step refused: {err}")
            return response
        obs = self.session.observe()
        self._publish_frame(obs)
        response.success = True
        response.collided = result.collided
        response.step_count = self.session.step_count
        response.pose = matrix_to_pose(base_pose_matrix(obs.pose.x, obs.pose.y, obs.pose.yaw))
        response.camera_tilt = float(obs.pose.tilt)
        response.stamp = ns_to_stamp(self.session.stamp_ns)
        response.message = "collided" if result.collided else ""
        return response

    def _on_reset(
        self, request: SimReset.Request, response: SimReset.Response
    ) -> SimReset.Response:
        episode: Episode | None
        try:
            if request.keep_pose:
                self.session.restart_here()
                episode = None
            elif request.episode_file:
                episode = self.session.reset_episode(request.episode_file, request.episode_id)
            else:
                start = (
                    (request.start_x, request.start_y, request.start_yaw)
                    if request.use_start else None
                )
                self.session.reset_world(request.world_seed, request.floor, start)
                episode = None
        except (ValueError, RuntimeError, OSError, KeyError) as err:
            response.success, response.message = False, f"reset refused: {err}"
            self.get_logger().warn(response.message)
            return response
        self._publish_classes()
        self._publish_frame(self.session.observe())
        if self.session.drive is not None:
            # Loading may take long: count ticks from now instead of dropping a backlog.
            self._physics_clock.restart(time.monotonic_ns())
        response.success = True
        response.scene = self.session.world.name
        response.goal_category = episode.goal_category if episode and request.episode_file else ""
        response.message = f"loaded {response.scene}"
        response.stamp = ns_to_stamp(self.session.stamp_ns)
        return response

    def _on_evaluate(
        self, request: EvaluateStop.Request, response: EvaluateStop.Response
    ) -> EvaluateStop.Response:
        try:
            ev = self.session.evaluate_stop(request.category)
        except (ValueError, RuntimeError) as err:
            response.success, response.message = False, str(err)
            return response
        response.success = True
        response.within_success_distance = ev.within_success_distance
        response.geodesic_distance = ev.geodesic_distance
        response.path_length = ev.path_length
        return response

    # -- cmd_vel mode -----------------------------------------------------------------
    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            self.session.command(msg.linear.x, msg.angular.z, time.monotonic())
        except ValueError as err:
            self._drops.drop("cmd_vel", str(err))

    def _on_physics(self) -> None:
        if not self.session.loaded:
            return
        now_ns = time.monotonic_ns()
        clock = self._physics_clock
        ticks = clock.due(now_ns)
        if clock.dropped > self._dropped_ticks:
            self.get_logger().warn(
                f"physics fell behind the wall clock: {clock.dropped - self._dropped_ticks} "
                f"ticks dropped ({clock.dropped} so far); sim time runs slow (camera_rate "
                "too high for this machine?)", throttle_duration_sec=5.0)
            self._dropped_ticks = clock.dropped
        if ticks == 0:
            return
        drive, sim = self.session.drive, self.session.sim
        assert drive is not None and sim is not None
        for _ in range(ticks):
            if self.session.tick(now_ns * 1e-9).new_contact:
                self.get_logger().warn(
                    f"contact {drive.contacts}: blocked by an obstacle at ({sim.pose.x:.3f}, "
                    f"{sim.pose.y:.3f}); the robot stopped short of it")
            if self._odom_divider.due(self.session.stamp_ns):
                self._publish_odom()
        if self._camera_divider.due(self.session.stamp_ns):
            self._publish_frame(self.session.observe())  # publishes /clock too
        else:
            self._pub_clock.publish(Clock(clock=ns_to_stamp(self.session.stamp_ns)))
        if self._drivers:
            self._publish_due_color()

    def _publish_odom(self) -> None:
        drive = self.session.drive
        assert drive is not None and self.session.sim is not None
        odom = drive.odom
        z = self.session.world.floor_z(self.session.sim.pose.floor)
        t_odom_base = base_pose_matrix(odom.x, odom.y, odom.yaw, z)
        msg = Odometry(header=self._header(self._odom_frame), child_frame_id=self._base_frame)
        msg.pose.pose = matrix_to_pose(t_odom_base)
        msg.twist.twist.linear.x = drive.linear  # in base_link, as REP 105 asks
        msg.twist.twist.angular.z = drive.angular
        self._pub_odom.publish(msg)
        if self._pub_tf is not None:
            pose = self.session.sim.pose
            t_map_base = base_pose_matrix(pose.x, pose.y, pose.yaw, z)
            # map -> odom is what a localiser would publish; here it is known exactly, which
            # drivers outputs do not give away.
            links = [(self._odom_frame, self._base_frame, t_odom_base)]
            if not self._drivers:
                links.insert(0, (self._map_frame, self._odom_frame,
                                 t_map_base @ np.linalg.inv(t_odom_base)))
            self._publish_transforms(links)

    # -- publishing -------------------------------------------------------------------
    def _header(self, frame_id: str) -> Header:
        return Header(stamp=ns_to_stamp(self.session.stamp_ns), frame_id=frame_id)

    def _publish_classes(self) -> None:
        msg = SegmentationClasses(header=self._header(self._camera_frame))
        for obj in self.session.world.objects:
            msg.ids.append(obj.instance_id)
            msg.categories.append(obj.category)
            msg.color_names.append(obj.color_name)
        self._pub_classes.publish(msg)

    def _publish_frame(self, obs: Observation) -> None:
        if self._drivers:
            self._publish_driver_frame(obs)
            return
        stamp = ns_to_stamp(self.session.stamp_ns)
        self._pub_clock.publish(Clock(clock=stamp))
        cam = self._header(self._camera_frame)
        t_map_base = base_pose_matrix(
            obs.pose.x, obs.pose.y, obs.pose.yaw, float(obs.T_map_optical[2, 3])
            - self.session.config.camera_height)
        self._pub_pose.publish(PoseStamped(header=self._header(self._map_frame),
                                           pose=matrix_to_pose(t_map_base)))
        self._pub_cam_pose.publish(PoseStamped(header=self._header(self._map_frame),
                                               pose=matrix_to_pose(obs.T_map_optical)))
        self._pub_info.publish(intrinsics_to_camera_info(obs.intrinsics, cam))
        self._pub_seg.publish(numpy_to_image(obs.seg, "32SC1", cam))
        self._pub_depth.publish(numpy_to_image(obs.depth, "32FC1", cam))
        self._pub_rgb.publish(numpy_to_image(obs.rgb, "rgb8", cam))
        if self._pub_tf is not None:
            self._publish_tf(t_map_base, obs)

    def _publish_driver_frame(self, obs: Observation) -> None:
        captured_ns = self.session.stamp_ns
        self._pub_clock.publish(Clock(clock=ns_to_stamp(captured_ns)))
        cam = self._header(self._camera_frame)
        self._pub_info.publish(intrinsics_to_camera_info(obs.intrinsics, cam))
        self._pub_depth.publish(numpy_to_image(obs.depth, "32FC1", cam))
        color_ns = captured_ns + self._color_offset_ns
        if color_ns > 0:
            color = Header(stamp=ns_to_stamp(color_ns), frame_id=self._camera_frame)
            self._pub_seg.publish(numpy_to_image(obs.seg, "32SC1", color))
            try:
                self._color_line.push(captured_ns, numpy_to_image(obs.rgb, "rgb8", color))
            except OverflowError as err:
                self._drops.drop("color_backlog", f"colour frame not sent: {err}")
        if self._pub_tf is not None:
            t_map_base = base_pose_matrix(
                obs.pose.x, obs.pose.y, obs.pose.yaw, float(obs.T_map_optical[2, 3])
                - self.session.config.camera_height)
            self._publish_tf(t_map_base, obs)
        self._publish_due_color()

    def _publish_due_color(self) -> None:
        for msg in self._color_line.due(self.session.stamp_ns):
            self._pub_rgb.publish(msg)

    def _publish_tf(self, t_map_base: np.ndarray, obs: Observation) -> None:
        t_base_cam = np.linalg.inv(t_map_base) @ obs.T_map_optical
        links = [(self._base_frame, self._camera_frame, t_base_cam)]
        if self.session.drive is None:  # in cmd_vel mode base_link's parent is odom
            links.insert(0, (self._map_frame, self._base_frame, t_map_base))
        self._publish_transforms(links)

    def _publish_transforms(self, links: list[tuple[str, str, np.ndarray]]) -> None:
        assert self._pub_tf is not None
        msg = TFMessage()
        for parent, child, t in links:
            pose = matrix_to_pose(t)
            tf = TransformStamped(header=self._header(parent), child_frame_id=child)
            tf.transform.translation.x = pose.position.x
            tf.transform.translation.y = pose.position.y
            tf.transform.translation.z = pose.position.z
            tf.transform.rotation = pose.orientation
            msg.transforms.append(tf)
        self._pub_tf.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros sim_bridge``."""
    run_node(SimBridge, args)

