"""Message <-> numpy conversion, in one place. Raises ConversionError on malformed input.

What comes off the wire is checked here, so every node refuses it alike: values are finite
where a number must be, sizes agree (data length, step, width * height), and dimensions are
bounded (image sides, grid cells, resolutions, principal point, field of view), so that no
core ever sizes an array or a kernel from a hostile number.
"""

from __future__ import annotations

import array
import math
from dataclasses import fields
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    Point,
    Pose,
    PoseStamped,
    PoseWithCovarianceStamped,
    Quaternion,
    Transform,
)
from nav_msgs.msg import MapMetaData, OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from numpy.typing import NDArray
from oval_interfaces.msg import Detection as DetectionMsg
from oval_interfaces.msg import Detections as DetectionsMsg
from oval_interfaces.msg import Frontier as FrontierMsg
from oval_interfaces.msg import FrontierArray, MemoryEntryArray, NavigationStatus
from oval_interfaces.msg import MemoryEntry as MemoryEntryMsg
from oval_interfaces.srv import ExecuteAction, QueryMemory
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from oval_ros.detections import Detection
from oval_ros.geometry import CameraIntrinsics, FloatArray
from oval_ros.localisation.pose_track import PoseSample
from oval_ros.mapping.frontiers import Frontier
from oval_ros.mapping.map_io import MapLimits
from oval_ros.mapping.obstacle_map import OccupancyExport
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.feed import MemoryUpdate
from oval_ros.navigation.goal_report import STATE_NAMES, GoalReport
from oval_ros.navigation.goal_runner import QueryAnswer, StepAnswer
from oval_ros.navigation.percept import Target, TargetKind

# encoding -> (numpy dtype, channels)
_ENCODINGS: dict[str, tuple[type, int]] = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "mono8": (np.uint8, 1),
    "32FC1": (np.float32, 1),
    "16UC1": (np.uint16, 1),
    "32SC1": (np.int32, 1),
}

# Longest accepted image side (pixels); 16K covers any camera a robot carries.
MAX_IMAGE_SIDE = 16384
# Widest accepted field of view of a pinhole camera_info (deg, each axis): beyond it the
# rays at the image border run nearly sideways and one depth pixel lands kilometres away.
MAX_FOV_DEG = 170.0
# Grids: cell sizes and origins as for map files; sides and cell count bounded too.
GRID_LIMITS = MapLimits()
MAX_GRID_SIDE = 32768
MAX_GRID_CELLS = 1 << 26
# Largest |coordinate| (m) of a frontier or memory entry taken from a message.
MAX_COORDINATE = GRID_LIMITS.max_origin
# Most poses of a path taken from a message (a 10 km path at 1 m spacing).
MAX_PATH_POSES = 10000


class ConversionError(ValueError):
    """A message that cannot be turned into valid data; the text says why."""


def stamp_to_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (exact; a key for synchronisation)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (exact)."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds_to_stamp(t: float) -> Time:
    """Float seconds -> builtin_interfaces/Time."""
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=min(round((t - sec) * 1e9), 999_999_999))


def image_to_numpy(msg: Image, expected: tuple[str, ...] | None = None) -> NDArray[np.generic]:
    """sensor_msgs/Image -> HxW or HxWxC array (a copy). 16UC1 depth stays in millimetres."""
    if expected is not None and msg.encoding not in expected:
        raise ConversionError(f"encoding {msg.encoding!r} not in {expected}")
    if msg.encoding not in _ENCODINGS:
        raise ConversionError(f"unsupported encoding {msg.encoding!r}")
    dtype, channels = _ENCODINGS[msg.encoding]
    item = np.dtype(dtype).itemsize
    if msg.width == 0 or msg.height == 0:
        raise ConversionError("empty image")
    if msg.width > MAX_IMAGE_SIDE or msg.height > MAX_IMAGE_SIDE:
        raise ConversionError(f"image of {msg.width}x{msg.height} pixels: each side must be "
                              f"at most {MAX_IMAGE_SIDE}")
    row_bytes = msg.width * channels * item
    if msg.step < row_bytes:
        raise ConversionError(f"step {msg.step} < width*channels*size {row_bytes}")
    if len(msg.data) != msg.step * msg.height:
        raise ConversionError(f"data has {len(msg.data)} bytes, expected {msg.step * msg.height}")
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
    wire = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    arr = raw[:, :row_bytes].copy().view(wire).astype(np.dtype(dtype), copy=False)
    return arr.reshape(msg.height, msg.width, channels) if channels > 1 else arr.reshape(
        msg.height, msg.width
    )


# Colour encodings a camera driver publishes that the nodes take (REP 118 names them; an
# OAK-D publishes bgr8, most USB drivers rgb8).
COLOR_ENCODINGS = ("rgb8", "bgr8")


def color_to_rgb(msg: Image) -> NDArray[np.uint8]:
    """A colour image (rgb8 or bgr8) -> HxWx3 uint8 RGB; other encodings are refused."""
    image = image_to_numpy(msg, COLOR_ENCODINGS).astype(np.uint8, copy=False)
    return np.ascontiguousarray(image[:, :, ::-1]) if msg.encoding == "bgr8" else image


def numpy_to_image(image: NDArray[np.generic], encoding: str, header: Header) -> Image:
    """HxW or HxWxC array -> sensor_msgs/Image with a tight step."""
    dtype, channels = _ENCODINGS[encoding]
    arr: NDArray[np.generic] = np.ascontiguousarray(image, dtype=dtype)
    if arr.ndim != (3 if channels > 1 else 2):
        raise ConversionError(f"array of shape {arr.shape} does not fit {encoding}")
    msg = Image()
    msg.header = header
    msg.height, msg.width = int(arr.shape[0]), int(arr.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = msg.width * channels * arr.itemsize
    msg.data = arr.tobytes()
    return msg


def depth_to_metres(msg: Image) -> NDArray[np.float32]:
    """Depth image (32FC1 metres, or 16UC1 millimetres with 0 = no return) -> float32 metres.

    Invalid pixels become NaN (REP 118), negative depths included; +/-inf are kept (too far
    / too near).
    """
    arr = image_to_numpy(msg, ("32FC1", "16UC1"))
    if msg.encoding == "16UC1":
        metres = arr.astype(np.float32) / 1000.0
        metres[arr == 0] = np.nan
        return metres
    metres = arr.astype(np.float32, copy=False)
    # A distance cannot be negative: such a pixel is invalid, not a point behind the camera
    # (-inf, "too near", stays).
    metres[(metres < 0.0) & np.isfinite(metres)] = np.nan
    return metres


def camera_info_to_intrinsics(msg: CameraInfo) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> CameraIntrinsics (K only; distortion must be zero).

    K must be a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1] (skew ignored) with the principal
    point on the image and a field of view of at most MAX_FOV_DEG per axis; binning and a
    region of interest are not supported.
    """
    k = [float(v) for v in msg.k]
    w, h = int(msg.width), int(msg.height)
    if w == 0 or h == 0 or len(k) != 9:
        raise ConversionError("camera_info without size or K")
    if w > MAX_IMAGE_SIDE or h > MAX_IMAGE_SIDE:
        raise ConversionError(f"camera_info of {w}x{h} pixels: each side must be at most "
                              f"{MAX_IMAGE_SIDE}")
    if not all(math.isfinite(v) for v in k) or k[0] <= 0.0 or k[4] <= 0.0:
        raise ConversionError("camera_info K is not a valid pinhole matrix")
    if abs(k[3]) > 1e-9 or abs(k[6]) > 1e-9 or abs(k[7]) > 1e-9 or abs(k[8] - 1.0) > 1e-9:
        raise ConversionError("camera_info K is not a valid pinhole matrix")
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (0.0 <= cx <= w and 0.0 <= cy <= h):
        raise ConversionError(f"camera_info principal point ({cx:g}, {cy:g}) is off the "
                              f"{w}x{h} image")
    # The widest half-angle is at the image border farthest from the principal point.
    widest = math.tan(math.radians(MAX_FOV_DEG / 2.0)) * (1.0 + 1e-9)  # 170 deg passes
    if max(cx, w - cx) / fx > widest or max(cy, h - cy) / fy > widest:
        raise ConversionError(f"camera_info field of view exceeds {MAX_FOV_DEG:g} deg "
                              f"(fx {fx:g}, fy {fy:g} px)")
    if not all(abs(float(d)) <= 1e-9 for d in msg.d):  # NaN fails too
        raise ConversionError("distorted images are not supported; rectify first")
    if msg.binning_x > 1 or msg.binning_y > 1:
        raise ConversionError("binned camera_info is not supported")
    roi = msg.roi
    if roi.width or roi.height or roi.x_offset or roi.y_offset:
        raise ConversionError("camera_info with a region of interest is not supported")
    return CameraIntrinsics(w, h, fx, fy, cx, cy)


def intrinsics_to_camera_info(intr: CameraIntrinsics, header: Header) -> CameraInfo:
    """CameraIntrinsics -> sensor_msgs/CameraInfo (plumb_bob with zero distortion)."""
    msg = CameraInfo()
    msg.header = header
    msg.width, msg.height = intr.width, intr.height
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    msg.k = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def quaternion_to_matrix(q: Quaternion) -> FloatArray:
    """Unit quaternion -> 3x3 rotation; rejects non-finite or far-from-unit quaternions."""
    w, x, y, z = float(q.w), float(q.x), float(q.y), float(q.z)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise ConversionError(f"quaternion norm {norm} is not 1")
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(r: FloatArray) -> Quaternion:
    """3x3 rotation -> unit quaternion (Shepperd's method, numerically stable)."""
    m = r
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (
            m[1, 0] - m[0, 1]
        ) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (
            m[0, 2] + m[2, 0]
        ) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (
            m[1, 2] + m[2, 1]
        ) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, (
            0.25 * s
        )
    return Quaternion(w=float(w), x=float(x), y=float(y), z=float(z))


def pose_to_matrix(pose: Pose) -> FloatArray:
    """geometry_msgs/Pose -> 4x4 transform; rejects non-finite positions."""
    p = pose.position
    xyz = np.array([p.x, p.y, p.z], dtype=np.float64)
    if not np.all(np.isfinite(xyz)):
        raise ConversionError("pose position is not finite")
    t = np.eye(4)
    t[:3, :3] = quaternion_to_matrix(pose.orientation)
    t[:3, 3] = xyz
    return t


def matrix_to_pose(t: FloatArray) -> Pose:
    """4x4 transform -> geometry_msgs/Pose."""
    pose = Pose()
    pose.position = Point(x=float(t[0, 3]), y=float(t[1, 3]), z=float(t[2, 3]))
    pose.orientation = matrix_to_quaternion(t[:3, :3])
    return pose


def path_to_points(msg: PathMsg, frame: str) -> FloatArray:
    """nav_msgs/Path -> (N, 2) x, y of its poses (N may be 0). Refuses a path whose
    header, or any pose's header, names a frame other than ``frame`` (empty = ``frame``),
    more than MAX_PATH_POSES poses, and non-finite coordinates or any beyond
    MAX_COORDINATE. Orientations are not read: a follower steers along the points."""
    frames = {msg.header.frame_id, *(p.header.frame_id for p in msg.poses)} - {"", frame}
    if frames:
        raise ConversionError(f"path in frame {sorted(frames)[0]!r}, expected {frame!r}")
    if len(msg.poses) > MAX_PATH_POSES:
        raise ConversionError(f"path of {len(msg.poses)} poses (at most {MAX_PATH_POSES})")
    points = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses],
                      dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise ConversionError("path holds a non-finite position")
    if points.size and float(np.max(np.abs(points))) > MAX_COORDINATE:
        raise ConversionError(f"path reaches beyond {MAX_COORDINATE:g} m from the origin")
    return points


def points_to_path(points: NDArray[np.floating], header: Header) -> PathMsg:
    """(N, 2) x, y -> nav_msgs/Path in ``header``'s frame, each pose heading towards the
    next (the last one keeps the previous heading)."""
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    msg = PathMsg(header=header)
    yaw = 0.0
    for i, (x, y) in enumerate(xy):
        if i + 1 < len(xy):
            yaw = math.atan2(xy[i + 1, 1] - y, xy[i + 1, 0] - x)
        pose = Pose(position=Point(x=float(x), y=float(y)),
                    orientation=Quaternion(z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)))
        msg.poses.append(PoseStamped(header=header, pose=pose))
    return msg


def pose_to_sample(pose: Pose, stamp: Time) -> PoseSample:
    """geometry_msgs/Pose at a stamp -> PoseSample; refuses a non-finite position, a
    non-finite or non-unit quaternion and a stamp before the epoch."""
    p, q = pose.position, pose.orientation
    try:
        return PoseSample(stamp_to_ns(stamp), np.array([p.x, p.y, p.z], dtype=np.float64),
                          np.array([q.w, q.x, q.y, q.z], dtype=np.float64))
    except ValueError as err:
        raise ConversionError(str(err)) from err


def odometry_to_sample(msg: Odometry) -> PoseSample:
    """nav_msgs/Odometry -> its pose (``child_frame_id`` in ``header.frame_id``) at its
    stamp; the frames are the caller's to check."""
    return pose_to_sample(msg.pose.pose, msg.header.stamp)


def pose_with_covariance_to_sample(msg: PoseWithCovarianceStamped) -> PoseSample:
    """geometry_msgs/PoseWithCovarianceStamped (a localiser's base pose) -> its pose at its
    stamp; the covariance is not used."""
    return pose_to_sample(msg.pose.pose, msg.header.stamp)


def transform_to_matrix(transform: Transform) -> FloatArray:
    """geometry_msgs/Transform (a TF lookup) -> 4x4; rejects non-finite translations and
    non-unit rotations."""
    v = transform.translation
    return pose_to_matrix(Pose(position=Point(x=v.x, y=v.y, z=v.z),
                               orientation=transform.rotation))


def detections_to_msg(detections: list[Detection], header: Header) -> DetectionsMsg:
    """Core detections -> oval_interfaces/Detections."""
    msg = DetectionsMsg(header=header)
    for d in detections:
        x0, y0, x1, y1 = d.box
        roi = RegionOfInterest(x_offset=x0, y_offset=y0, width=x1 - x0, height=y1 - y0)
        msg.detections.append(DetectionMsg(label=d.label, score=float(d.score), box=roi))
    return msg


def msg_to_detections(msg: DetectionsMsg) -> list[Detection]:
    """oval_interfaces/Detections -> core detections (validation is the memory core's job)."""
    out = []
    for d in msg.detections:
        b = d.box
        box = (int(b.x_offset), int(b.y_offset), int(b.x_offset + b.width),
               int(b.y_offset + b.height))
        out.append(Detection(label=str(d.label), score=float(d.score), box=box))
    return out


def occupancy_to_msg(occ: OccupancyExport, header: Header, floor_z: float = 0.0) -> OccupancyGrid:
    """Core occupancy export (row = y) -> nav_msgs/OccupancyGrid (row-major from origin)."""
    data = np.asarray(occ.data, dtype=np.int8)
    msg = OccupancyGrid(header=header)
    msg.info = MapMetaData(resolution=float(occ.resolution), width=int(data.shape[1]),
                           height=int(data.shape[0]))
    msg.info.map_load_time = header.stamp
    msg.info.origin.position = Point(x=float(occ.origin[0]), y=float(occ.origin[1]),
                                     z=float(floor_z))
    msg.info.origin.orientation.w = 1.0
    msg.data = array.array("b", data.tobytes())
    return msg


def msg_to_occupancy(msg: OccupancyGrid) -> OccupancyExport:
    """nav_msgs/OccupancyGrid -> core export.

    Refused: a resolution outside the map files' range (GRID_LIMITS), sides beyond
    MAX_GRID_SIDE or MAX_GRID_CELLS cells, data of another length than width * height,
    cell values outside -1..100, a non-finite or far origin and a rotated one.
    """
    info = msg.info
    res = float(info.resolution)
    lim = GRID_LIMITS
    if not (math.isfinite(res) and lim.min_resolution <= res <= lim.max_resolution):
        raise ConversionError(f"map resolution {res:g} m is outside {lim.min_resolution:g}.."
                              f"{lim.max_resolution:g} m")
    w, h = int(info.width), int(info.height)
    if w > MAX_GRID_SIDE or h > MAX_GRID_SIDE or w * h > MAX_GRID_CELLS:
        raise ConversionError(f"map of {w}x{h} cells exceeds {MAX_GRID_SIDE} per side or "
                              f"{MAX_GRID_CELLS} in all")
    if len(msg.data) != w * h:
        raise ConversionError(f"map data has {len(msg.data)} cells, expected {w * h}")
    origin = info.origin.position
    xy = (float(origin.x), float(origin.y))
    if not all(math.isfinite(v) and abs(v) <= lim.max_origin for v in (*xy, origin.z)):
        raise ConversionError(f"map origin is not finite or farther than {lim.max_origin:g} m")
    q = info.origin.orientation
    # Written so that NaN fails every comparison: only the identity (either sign) passes.
    if not (abs(abs(q.w) - 1.0) <= 1e-6 and all(abs(v) <= 1e-6 for v in (q.x, q.y, q.z))):
        raise ConversionError("rotated map origins are not supported")
    data = np.asarray(msg.data, dtype=np.int8)
    if data.size and (int(data.min()) < -1 or int(data.max()) > 100):
        raise ConversionError("map cells must be -1 (unknown) or 0..100")
    return OccupancyExport(data.reshape(h, w).copy(), xy, res)


def frontiers_to_msg(frontiers: list[Frontier], header: Header, z: float = 0.0) -> FrontierArray:
    """Core frontiers -> oval_interfaces/FrontierArray."""
    msg = FrontierArray(header=header)
    for f in frontiers:
        msg.frontiers.append(FrontierMsg(
            id=f.id, size=f.size, position=Point(x=f.position[0], y=f.position[1], z=z)))
    return msg


def msg_to_frontiers(msg: FrontierArray) -> list[Frontier]:
    """oval_interfaces/FrontierArray -> core frontiers (without their cell lists); those with
    a non-finite position or one beyond MAX_COORDINATE are left out."""
    return [
        Frontier(int(f.id), (float(f.position.x), float(f.position.y)), int(f.size),
                 np.zeros((0, 2), dtype=np.int64))
        for f in msg.frontiers
        if abs(f.position.x) <= MAX_COORDINATE and abs(f.position.y) <= MAX_COORDINATE
    ]


def entry_to_msg(entry: MemoryEntry, bins: tuple[int, int, int]) -> MemoryEntryMsg:
    """Core memory entry -> oval_interfaces/MemoryEntry (crops stay in the memory node)."""
    x, y, z = (float(v) for v in entry.position)
    return MemoryEntryMsg(
        id=int(entry.id), label=entry.label, position=Point(x=x, y=y, z=z),
        confidence=float(entry.confidence),
        histogram=array.array("f", np.asarray(entry.histogram, dtype=np.float32).tobytes()),
        histogram_bins=list(bins), crop_count=len(entry.crops),
        observations=int(entry.observations), first_seen=seconds_to_stamp(entry.first_seen),
        last_seen=seconds_to_stamp(entry.last_seen), scene_key=entry.scene_key,
        labels=list(entry.labels), label_weights=[float(w) for w in entry.labels.values()],
        rejections=int(entry.rejections), extent=float(entry.extent),
    )


def update_to_msg(update: MemoryUpdate, frame_id: str, bins: tuple[int, int, int]
                  ) -> MemoryEntryArray:
    """Core memory update -> oval_interfaces/MemoryEntryArray (snapshot or change), stamped
    with the update's frame."""
    return MemoryEntryArray(
        header=Header(stamp=ns_to_stamp(update.stamp), frame_id=frame_id),
        session=int(update.session), revision=int(update.revision),
        full=bool(update.full), entries=[entry_to_msg(e, bins) for e in update.entries],
        removed_ids=[int(i) for i in update.removed])


def msg_to_update(msg: MemoryEntryArray) -> tuple[MemoryUpdate, list[str]]:
    """oval_interfaces/MemoryEntryArray -> core update, and why each entry left out was
    malformed (a malformed entry does not void the rest)."""
    entries, errors = [], []
    for e in msg.entries:
        try:
            entries.append(msg_to_entry(e))
        except ConversionError as err:
            errors.append(str(err))
    return MemoryUpdate(int(msg.session), int(msg.revision), bool(msg.full),
                        stamp_to_ns(msg.header.stamp), tuple(entries),
                        tuple(int(i) for i in msg.removed_ids)), errors


def msg_to_entry(msg: MemoryEntryMsg) -> MemoryEntry:
    """oval_interfaces/MemoryEntry -> core entry without crops (a subscriber's mirror)."""
    position = np.array([msg.position.x, msg.position.y, msg.position.z], dtype=np.float64)
    if not np.all(np.abs(position) <= MAX_COORDINATE):  # NaN fails too
        raise ConversionError(f"entry {msg.id} has a non-finite or far position")
    if not (0.0 <= msg.confidence <= 1.0 and 0.0 <= msg.extent <= MAX_COORDINATE):
        raise ConversionError(f"entry {msg.id}: confidence {msg.confidence:g} outside 0..1 "
                              f"or extent {msg.extent:g} m invalid")
    histogram = np.asarray(msg.histogram, dtype=np.float32)
    if not np.all(histogram >= 0.0) or not np.all(np.isfinite(histogram)):
        raise ConversionError(f"entry {msg.id} has a negative or non-finite histogram")
    weights = [float(w) for w in msg.label_weights]
    if len(weights) != len(msg.labels):
        raise ConversionError(f"entry {msg.id}: {len(msg.labels)} labels, "
                              f"{len(weights)} weights")
    if not all(math.isfinite(w) and w >= 0.0 for w in weights):
        raise ConversionError(f"entry {msg.id} has a negative or non-finite label weight")
    return MemoryEntry(
        id=int(msg.id), label=str(msg.label), position=position,
        histogram=histogram,
        confidence=float(msg.confidence), first_seen=stamp_to_seconds(msg.first_seen),
        last_seen=stamp_to_seconds(msg.last_seen), observations=int(msg.observations),
        scene_key=str(msg.scene_key),
        labels=dict(zip((str(v) for v in msg.labels), weights, strict=True)),
        rejections=int(msg.rejections), extent=float(msg.extent),
    )


# NavigationStatus's STATE_* numbers by state name (FindObject.Feedback's state is one too).
STATE_NUMBERS: dict[str, int] = {
    name: getattr(NavigationStatus, f"STATE_{name.upper()}") for name in STATE_NAMES}


def report_to_msg(report: GoalReport, cls: type[Any]) -> Any:
    """A NavigationStatus, FindObject.Feedback or FindObject.Result (``cls``) with every
    field it has taken from ``report``: ``state`` as the STATE_* number, ``state_name`` its
    name, ``stopped`` from the outcome (a status's header is the caller's)."""
    values = {f.name: getattr(report, f.name) for f in fields(report)}
    values.update(state=STATE_NUMBERS[report.state], state_name=report.state,
                  stopped=report.stopped)
    wanted = cls.get_fields_and_field_types()
    return cls(**{name: list(v) if isinstance(v, tuple) else v
                  for name, v in values.items() if name in wanted})


def goal_markers(header: Header, target: Target | None,
                 path: tuple[tuple[float, float], ...]) -> MarkerArray:
    """The markers of a running goal: its planned path (a red line, when it has two
    points) and its target (a disc: orange for a memory candidate, blue for a frontier)."""
    markers = MarkerArray(markers=[Marker(header=header, action=Marker.DELETEALL)])
    if len(path) > 1:
        line = Marker(header=header, ns="path", id=0, type=Marker.LINE_STRIP,
                      action=Marker.ADD, color=ColorRGBA(r=0.9, g=0.1, b=0.1, a=0.9))
        line.pose.orientation.w = 1.0
        line.scale.x = 0.04
        line.points = [Point(x=x, y=y, z=0.02) for x, y in path]
        markers.markers.append(line)
    if target is not None:
        m = Marker(header=header, ns="target", id=0, type=Marker.CYLINDER, action=Marker.ADD)
        m.pose.position = Point(x=float(target.xy[0]), y=float(target.xy[1]), z=0.05)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 0.3
        m.scale.z = 0.1
        candidate = target.kind is TargetKind.CANDIDATE
        m.color = ColorRGBA(r=1.0 if candidate else 0.2, g=0.4, b=0.0 if candidate else 1.0,
                            a=0.8)
        m.text = target.label
        markers.markers.append(m)
    return markers


def query_answer(response: QueryMemory.Response | None) -> QueryAnswer:
    """memory/query's response as the goal runner takes it (None: the call failed)."""
    if response is None:
        return QueryAnswer(False, "memory/query failed without an answer")
    return QueryAnswer(bool(response.success), str(response.message), tuple(response.terms),
                       tuple(response.synonym_sources), tuple(response.modifiers),
                       bool(response.known), tuple(response.competing))


def step_answer(response: ExecuteAction.Response | None) -> StepAnswer:
    """An ExecuteAction response as the goal runner takes it (None: the call failed)."""
    if response is None:
        return StepAnswer(False, "the call failed without an answer")
    return StepAnswer(bool(response.success), str(response.message), bool(response.collided),
                      stamp_to_ns(response.stamp))
