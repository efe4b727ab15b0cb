"""``sim_bridge`` node: the pybullet world as a robot's sensors, plus evaluation services.

Publishes, with one stamp per frame (sim time, also on /clock): colour (rgb8), depth (32FC1
metres, REP 118), camera_info, the instance-segmentation image (32SC1), the camera's optical
pose and the robot's base pose in ``map``; TF map -> base_link -> camera when tf2_msgs is
available (a real Jazzy install). Actions come through the ``sim/step`` service.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped
from oval_interfaces.msg import SegmentationClasses
from oval_interfaces.srv import EvaluateStop, SimReset, SimStep
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from oval_ros import qos
from oval_ros.geometry import base_pose_matrix
from oval_ros.nodes.common import declare, run_node
from oval_ros.ros_convert import (
    intrinsics_to_camera_info,
    matrix_to_pose,
    ns_to_stamp,
    numpy_to_image,
)
from sim_bridge.episodes import Episode
from sim_bridge.session import SimSession
from sim_bridge.simulator import Observation, SimConfig

try:  # tf2_msgs ships with ROS 2 Jazzy, not with the PyPI wheels.
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None


class SimBridge(Node):
    """Thin adapter around :class:`sim_bridge.session.SimSession`."""

    def __init__(self) -> None:
        super().__init__("sim_bridge")
        width = declare(self, "width", 320, "image width in pixels", 32, 1920, read_only=True)
        height = declare(self, "height", 240, "image height in pixels", 24, 1080, read_only=True)
        cfg = SimConfig(
            width=width,
            height=height,
            hfov_deg=declare(self, "hfov_deg", 79.0, "horizontal field of view (deg)", 1.0,
                             170.0, read_only=True),
            camera_height=declare(self, "camera_height", 0.88, "camera height above the floor"
                                  " (m)", 0.1, 1.19, read_only=True),
            depth_min=declare(self, "depth_min", 0.5, "nearest valid depth (m)", 0.0, 10.0,
                              read_only=True),
            depth_max=declare(self, "depth_max", 5.0, "farthest valid depth (m)", 0.1, 20.0,
                              read_only=True),
        )
        step_duration = declare(self, "step_duration", 0.25, "sim time per action (s)", 0.001,
                                10.0, read_only=True)
        self._world_seed = declare(self, "world_seed", 0, "world loaded at start-up", 0,
                                   2**31 - 1)
        self._floor = declare(self, "floor", 0, "floor the robot starts on", 0, 16)
        self._map_frame = declare(self, "map_frame", "map", "fixed frame (REP 105)")
        self._base_frame = declare(self, "base_frame", "base_link", "robot base frame")
        self._camera_frame = declare(self, "camera_frame", "camera_color_optical_frame",
                                     "camera optical frame (z forward, x right, y down)")
        self.session = SimSession(cfg, step_duration)

        self._pub_rgb = self.create_publisher(
            Image, "camera/color/image_raw", qos.SENSOR_PUB)
        self._pub_depth = self.create_publisher(
            Image, "camera/depth/image_raw", qos.SENSOR_PUB)
        self._pub_seg = self.create_publisher(
            Image, "camera/segmentation/image_raw", qos.SENSOR_PUB)
        self._pub_info = self.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB)
        self._pub_cam_pose = self.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB)
        self._pub_pose = self.create_publisher(PoseStamped, "pose", qos.SENSOR_PUB)
        self._pub_classes = self.create_publisher(
            SegmentationClasses, "sim/segmentation_classes", qos.LATCHED)
        self._pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self._pub_tf = (
            self.create_publisher(TFMessage, "/tf", qos.COMMANDS) if TFMessage else None
        )
        self.create_service(SimStep, "sim/step", self._on_step)
        self.create_service(SimReset, "sim/reset", self._on_reset)
        # Ground truth: for the evaluator only; no robot node calls it.
        self.create_service(EvaluateStop, "evaluation/evaluate_stop", self._on_evaluate)

        if declare(self, "load_on_start", True, "load world_seed at start-up"):
            self.session.reset_world(self._world_seed, self._floor, None)
            self._publish_classes()
            self._publish_frame(self.session.observe())
        self.get_logger().info(
            f"sim_bridge ready ({width}x{height}); tf {'on' if self._pub_tf else 'off'}")

    # -- services ---------------------------------------------------------------------
    def _on_step(self, request: SimStep.Request, response: SimStep.Response) -> SimStep.Response:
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

    def _publish_tf(self, t_map_base: np.ndarray, obs: Observation) -> None:
        assert self._pub_tf is not None
        t_base_cam = np.linalg.inv(t_map_base) @ obs.T_map_optical
        msg = TFMessage()
        for parent, child, t in ((self._map_frame, self._base_frame, t_map_base),
                                 (self._base_frame, self._camera_frame, t_base_cam)):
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

