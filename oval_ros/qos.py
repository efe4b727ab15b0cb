"""Every QoS profile of the graph, defined once (REP 2003)."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# Subscribers of sensor streams (images, camera_info, camera pose, detections): best effort,
# so they connect to reliable and best-effort publishers alike and never stall on loss.
SENSOR_SUB = qos_profile_sensor_data

# The same streams received reliably and transient-local: for reproducible runs (the
# mission and the ROS-level tests), where a dropped frame would make a ROS run differ from
# the in-process one; transient-local, so a reader matched just after a frame was sent
# still gets it. Needs our publishers (reliable, transient-local).
SENSOR_SUB_RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def sensor_subscription(reliable: bool) -> QoSProfile:
    """The sensor subscription profile a node's ``reliable_sensors`` parameter selects."""
    return SENSOR_SUB_RELIABLE if reliable else SENSOR_SUB

# Publishers of sensor streams: reliable (the "system default" REP 2003 asks drivers for)
# and transient-local (the last frames wait for late readers), compatible with reliable and
# best-effort, volatile and transient-local subscribers.
SENSOR_PUB = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Maps and "latest state" topics (map, explored area, frontiers, memory, status): reliable and
# transient-local so a late subscriber gets the last message at once.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Incremental updates (memory/changes): reliable and in order; volatile, since a late
# subscriber starts from the latched snapshot; a history deep enough that a slow subscriber
# does not miss changes between two snapshots (a gap waits for the next snapshot).
CHANGES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=64, reliability=ReliabilityPolicy.RELIABLE
)

# Commands and events that must not be lost (discrete actions).
COMMANDS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE
)

# Velocity command subscribers (cmd_vel): best effort, so they match reliable and best-effort
# publishers (controllers, teleop, joystick drivers) alike; depth 1, only the newest command
# matters, and a lost one is covered by the driver's watchdog (cmd_vel_timeout).
VELOCITY_SUB = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)

# /clock, as rosgraph publishes it.
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)
