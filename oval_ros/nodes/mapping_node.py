"""``mapping`` node: depth + camera_info + camera pose -> map, explored area, frontiers.

Inputs are matched to the depth frame by nearest stamp within ``sync_slop`` (the pose is
the one it was taken from). Outputs carry the depth stamp of the newest integrated frame,
so a consumer knows which frame a map reflects.

The depth band, obstacle heights, stride, speck area and frontier clustering apply from the
next frame, the jump check at once (:mod:`oval_ros.node_kit.runtime_params`); what sizes the
grid, the files and the subscriptions is read-only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.msg import FrontierArray
from oval_interfaces.srv import MapFile
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import ColorRGBA, Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from oval_ros import qos
from oval_ros.files import FileArea, default_root
from oval_ros.mapping.frontiers import FrontierConfig, extract_frontiers
from oval_ros.mapping.grid import GridLimitError
from oval_ros.mapping.map_io import MapFileError, MapLimits, load_map, save_map
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.node_kit.common import DropCounter, guard_callback, guard_service, run_node
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.runtime_params import (
    AT_ONCE,
    QOS_FIXED,
    SHARED_FRAMES,
    RuntimeParameters,
    fixed,
)
from oval_ros.node_kit.stamp_params import declare_stamp_guard, declare_sync_slop
from oval_ros.ros_convert import (
    ConversionError,
    camera_info_to_intrinsics,
    depth_to_metres,
    frontiers_to_msg,
    occupancy_to_msg,
    pose_to_matrix,
    stamp_to_ns,
)
from oval_ros.stamp_guard import StampGuard
from oval_ros.sync import StampSynchronizer

NEXT_FRAME = "applies from the next frame"
# ObstacleMapConfig fields settable at runtime (the map reads its config per frame).
MAP_RUNTIME = ("min_depth", "max_depth", "obstacle_min_height", "obstacle_max_height",
               "pixel_stride", "speck_max_area")
FRONTIER_RUNTIME = ("frontier_dbscan_eps", "frontier_dbscan_min_samples",
                    "frontier_min_cluster_cells")


def map_config(base: ObstacleMapConfig, v: Mapping[str, Any]) -> ObstacleMapConfig:
    """``base`` with the runtime fields of ``v``; ValueError when the bands are empty."""
    config = replace(base, **{name: v[name] for name in MAP_RUNTIME})
    if not config.min_depth < config.max_depth:
        raise ValueError(f"min_depth {config.min_depth} must be below max_depth "
                         f"{config.max_depth}")
    if not config.obstacle_min_height < config.obstacle_max_height:
        raise ValueError(f"obstacle_min_height {config.obstacle_min_height} must be below "
                         f"obstacle_max_height {config.obstacle_max_height}")
    return config


def frontier_config(v: Mapping[str, Any]) -> FrontierConfig:
    """Frontier clustering from parameter values."""
    return FrontierConfig(dbscan_eps=v["frontier_dbscan_eps"],
                          dbscan_min_samples=v["frontier_dbscan_min_samples"],
                          min_cluster_cells=v["frontier_min_cluster_cells"])


class MappingNode(Node):
    """Thin adapter around :class:`oval_ros.mapping.obstacle_map.ObstacleMap`."""

    def __init__(self) -> None:
        super().__init__("mapping")
        robot = declare_robot(self)
        p = self._params = RuntimeParameters(self)
        base = ObstacleMapConfig(
            resolution=fixed(self, "resolution", 0.05, "grid cell size (m)",
                             "sizes the grid at start", 0.01, 1.0),
            robot_radius=robot.radius + fixed(
                self, "inflation_margin", 0.0, "obstacles are inflated by robot.radius plus "
                "this (m): localisation error", "the inflation kernel is built at start",
                0.0, 1.0),
            max_extent=fixed(self, "max_map_extent", 250.0, "largest side of the map: frames "
                             "that would grow it further are refused (m)",
                             "bounds the grid made at start", 1.0, 5000.0),
        )
        # Mapping may trust a narrower range than the sensor reports (far stereo depth).
        p.declare("min_depth", robot.sensor.depth_min, "nearest depth used for mapping (m; "
                  "default robot.sensor.depth_min; below max_depth)", 0.0, 10.0, NEXT_FRAME)
        p.declare("max_depth", robot.sensor.depth_max, "farthest depth used for mapping (m; "
                  "default robot.sensor.depth_max)", 0.1, 20.0, NEXT_FRAME)
        p.declare("obstacle_min_height", 0.10, "lowest obstacle point above the floor (m; "
                  "below obstacle_max_height)", 0.0, 2.0, NEXT_FRAME)
        p.declare("obstacle_max_height", 1.5, "highest obstacle point above the floor (m)",
                  0.1, 5.0, NEXT_FRAME)
        p.declare("pixel_stride", 2, "use every n-th pixel row/column", 1, 16, NEXT_FRAME)
        p.declare("speck_max_area", 0.1, "enclosed unexplored blobs up to this area are "
                  "absorbed (m^2)", 0.0, 10.0, NEXT_FRAME)
        self._config = p.bind(MAP_RUNTIME, partial(map_config, base), self._set_map_config)
        p.declare("frontier_dbscan_eps", 0.15, "DBSCAN eps (m)", 0.01, 5.0, NEXT_FRAME)
        p.declare("frontier_dbscan_min_samples", 3, "DBSCAN min_samples", 1, 100, NEXT_FRAME)
        p.declare("frontier_min_cluster_cells", 8, "smaller frontier clusters are dropped",
                  1, 10000, NEXT_FRAME)
        self._frontier_config = p.bind(FRONTIER_RUNTIME, frontier_config,
                                       partial(setattr, self, "_frontier_config"))
        # floor_z = camera z - the camera's height above the floor.
        self._camera_height = robot.camera.height
        p.declare("max_speed", 2.0, "poses implying a faster motion are rejected as jumps "
                  "(m/s)", 0.01, 100.0, AT_ONCE)
        p.declare("jump_slack", 0.3, "distance always accepted between two frames (m)",
                  0.0, 100.0, AT_ONCE)
        self._max_speed, self._jump_slack = p.bind(
            ("max_speed", "jump_slack"), lambda v: (v["max_speed"], v["jump_slack"]),
            self._set_jump_check)
        self._map_frame = fixed(self, "map_frame", "map", "frame of the published map",
                                SHARED_FRAMES)
        self._files, self._limits = self._map_files()
        self.map = ObstacleMap(self._config)
        sensor_qos = qos.sensor_subscription(fixed(
            self, "reliable_sensors", False, "receive sensor streams reliably (reproducible "
            "runs) instead of best effort (REP 2003)",
            QOS_FIXED))
        self.drops = DropCounter(self)
        self._sync = StampGuard(
            StampSynchronizer(("depth", "info", "pose"),
                              on_discard=lambda why: self.drops.drop("unmatched_stamp", why),
                              pivot="depth", slop=declare_sync_slop(self)),
            declare_stamp_guard(self), on_refuse=lambda why: self.drops.drop("future_stamp", why),
            on_restart=self._on_time_restart)
        self._last_pose: tuple[int, np.ndarray] | None = None

        self._pub_map = self.create_publisher(OccupancyGrid, "map", qos.LATCHED)
        self._pub_explored = self.create_publisher(OccupancyGrid, "explored_area", qos.LATCHED)
        self._pub_frontiers = self.create_publisher(FrontierArray, "frontiers", qos.LATCHED)
        self._pub_markers = self.create_publisher(MarkerArray, "frontier_markers", qos.LATCHED)
        # Every callback behind the last-resort guard (oval_ros.node_kit.common): what the
        # checks miss is counted and dropped (or answered as failed), the node keeps running.
        for stream, cls, topic in (("depth", Image, "camera/depth/image_raw"),
                                   ("info", CameraInfo, "camera/camera_info"),
                                   ("pose", PoseStamped, "camera/pose")):
            self.create_subscription(cls, topic, guard_callback(
                self.drops, topic, partial(self._on_input, stream)), sensor_qos)
        for srv, name, callback in ((Trigger, "map/clear", self._on_clear),
                                    (MapFile, "map/save", self._on_save),
                                    (MapFile, "map/load", self._on_load)):
            self.create_service(srv, name, guard_service(self.drops, name, callback))
        p.seal()

    def _set_map_config(self, config: ObstacleMapConfig) -> None:
        self._config = self.map.config = config

    def _set_jump_check(self, values: tuple[float, float]) -> None:
        self._max_speed, self._jump_slack = values

    def _map_files(self) -> tuple[FileArea, MapLimits]:
        """The folder map/save and map/load are confined to, and what a loaded map may be."""
        map_dir = fixed(self, "map_dir", "", "folder map/save and map/load are confined to "
                        "('' = $ROS_HOME/oval/maps)", "the folder is made and confined to "
                        "at start")
        self._params.declare("max_map_cells", MapLimits.max_cells, "map/load refuses images "
                             "with more pixels per side", 16, 32768, "applies from the next "
                             "map/load")
        limits = self._params.bind(["max_map_cells"], lambda v: MapLimits(
            max_cells=int(v["max_map_cells"])), partial(setattr, self, "_limits"))
        area = FileArea(map_dir or default_root("maps"), "map folder")
        try:
            area.ensure()
        except OSError as err:
            # Not fatal: mapping works without files; the services answer why they cannot.
            self.get_logger().warn(f"map folder {area.root} cannot be created: {err}")
        return area, limits

    # -- input ------------------------------------------------------------------------
    def _on_input(self, stream: str, msg: Image | CameraInfo | PoseStamped) -> None:
        for frame in self._sync.add(stream, stamp_to_ns(msg.header.stamp), msg,
                                    self.get_clock().now().nanoseconds):
            self._integrate(frame["depth"], frame["info"], frame["pose"])

    def _on_time_restart(self, message: str) -> None:
        # The last pose's stamp is of the old time base: a jump check against it is void.
        self._last_pose = None
        self.get_logger().warn(message, throttle_duration_sec=5.0)

    def _integrate(self, depth_msg: Image, info: CameraInfo, pose: PoseStamped) -> None:
        try:
            depth = depth_to_metres(depth_msg)
            intrinsics = camera_info_to_intrinsics(info)
            t_map_optical = pose_to_matrix(pose.pose)
        except ConversionError as err:
            self.drops.drop("malformed", str(err))
            return
        if pose.header.frame_id != self._map_frame:
            self.drops.drop("wrong_frame", f"camera pose in {pose.header.frame_id!r}")
            return
        stamp_ns = stamp_to_ns(depth_msg.header.stamp)
        if self._is_jump(stamp_ns, t_map_optical[:3, 3]):
            return
        floor_z = float(t_map_optical[2, 3]) - self._camera_height
        try:
            self.map.integrate(depth, intrinsics, t_map_optical, floor_z)
        except GridLimitError as err:
            self.drops.drop("map_too_large", f"{err}; call map/clear after relocating the "
                            "robot, or raise max_map_extent")
            return
        except ValueError as err:
            self.drops.drop("rejected_frame", str(err))
            return
        self._last_pose = (stamp_ns, t_map_optical[:3, 3].copy())
        self._publish(depth_msg.header, (float(t_map_optical[0, 3]),
                                         float(t_map_optical[1, 3])), floor_z)

    def _is_jump(self, stamp_ns: int, position: np.ndarray) -> bool:
        if self._last_pose is None:
            return False
        last_ns, last = self._last_pose
        dt = (stamp_ns - last_ns) * 1e-9
        moved = float(np.linalg.norm(position[:2] - last[:2]))
        if moved > self._max_speed * max(dt, 0.0) + self._jump_slack:
            self.drops.drop("pose_jump", f"{moved:.2f} m in {dt:.2f} s; call map/clear "
                            "after relocating the robot")
            return True
        return False

    # -- output -----------------------------------------------------------------------
    def _publish(self, source: Header, robot_xy: tuple[float, float], floor_z: float) -> None:
        header = Header(stamp=source.stamp, frame_id=self._map_frame)
        occ = self.map.to_occupancy()
        self._pub_map.publish(occupancy_to_msg(occ, header, floor_z))
        # The explored area and the markers are for people (rviz, a recording): built
        # only while someone subscribes, the frame's cost is the robot's.
        if self._pub_explored.get_subscription_count():
            explored = np.where(occ.data >= 0, 0, -1).astype(np.int8)
            self._pub_explored.publish(occupancy_to_msg(
                OccupancyExport(explored, occ.origin, occ.resolution), header, floor_z))
        frontiers = frontiers_to_msg(
            extract_frontiers(self.map, robot_xy, self._frontier_config), header, floor_z)
        self._pub_frontiers.publish(frontiers)
        if self._pub_markers.get_subscription_count():
            self._pub_markers.publish(self._markers(frontiers))

    @staticmethod
    def _markers(frontiers: FrontierArray) -> MarkerArray:
        out = MarkerArray(markers=[Marker(header=frontiers.header, ns="frontiers",
                                          action=Marker.DELETEALL)])
        for f in frontiers.frontiers:
            m = Marker(header=frontiers.header, ns="frontiers", id=int(f.id),
                       type=Marker.SPHERE, action=Marker.ADD)
            m.pose.position = f.position
            m.pose.orientation.w = 1.0
            size = 0.15 + 0.05 * math.log1p(f.size)
            m.scale.x = m.scale.y = m.scale.z = size
            m.color = ColorRGBA(r=0.1, g=0.6, b=1.0, a=0.9)
            out.markers.append(m)
        return out

    # -- services ---------------------------------------------------------------------
    def _on_clear(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.map.clear()
        self._last_pose = None
        self._sync.reset()
        response.success, response.message = True, "map cleared"
        return response

    def _refuse(self, what: str, why: str, response: MapFile.Response) -> MapFile.Response:
        """A refused file request: answered, logged and counted; the map is untouched."""
        response.success, response.message = False, f"cannot {what}: {why}"
        self.drops.drop(f"map_{what}", response.message)
        return response

    def _on_save(self, request: MapFile.Request, response: MapFile.Response) -> MapFile.Response:
        try:
            yaml_path = save_map(self.map.to_occupancy(), request.path, self._files,
                                 overwrite=bool(request.overwrite))
        except (MapFileError, OSError) as err:
            return self._refuse("save", str(err), response)
        response.success = True
        response.message = f"saved {self._files.name_of(yaml_path)!r} (and its image) in the " \
            "map folder"
        return response

    def _on_load(self, request: MapFile.Request, response: MapFile.Response) -> MapFile.Response:
        try:
            occ = load_map(request.path, self._files, self._limits)
            new_map = ObstacleMap.from_occupancy(occ, self._config)
        except (MapFileError, ValueError, OSError) as err:  # from_occupancy: ValueError
            return self._refuse("load", str(err), response)
        self.map = new_map
        self._last_pose = None
        self._sync.reset()
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._map_frame)
        self._pub_map.publish(occupancy_to_msg(occ, header))
        response.success, response.message = True, f"loaded {occ.data.shape[1]}x" \
            f"{occ.data.shape[0]} cells"
        return response


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros mapping``."""
    run_node(MappingNode, args)
