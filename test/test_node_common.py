"""run_node: a Ctrl-C racing with start-up is a clean stop; a real error still surfaces."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from oval_ros.node_kit.common import run_node


def test_error_after_shutdown_is_a_clean_stop() -> None:
    built: list[bool] = []

    def interrupted_while_building() -> Node:
        node = Node("starting")
        rclpy.shutdown()  # what a Ctrl-C does while the constructor still runs
        node.create_publisher(String, "chatter", 1).publish(String(data="x"))
        built.append(True)
        return node

    run_node(interrupted_while_building, [])
    assert not built and not rclpy.ok()


def test_error_while_running_is_raised() -> None:
    def broken() -> Node:
        raise ValueError("bad parameter")

    with pytest.raises(ValueError, match="bad parameter"):
        run_node(broken, [])
    assert not rclpy.ok()
