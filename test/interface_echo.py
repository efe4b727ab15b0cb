"""Test peer process: echoes every custom message and answers every custom service.

Messages arriving on ``echo_in/<Type>`` are republished on ``echo_out/<Type>``; each service
``echo_srv/<Type>`` answers with ``sample(Response, seed_of(request))``.
"""

from __future__ import annotations

import importlib
from typing import Any

import rclpy
from interface_samples import MESSAGES, SERVICES, sample, seed_of
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class Echo(Node):
    def __init__(self) -> None:
        super().__init__("interface_echo")
        msgs = importlib.import_module("oval_interfaces.msg")
        srvs = importlib.import_module("oval_interfaces.srv")
        for name in MESSAGES:
            cls = getattr(msgs, name)
            pub = self.create_publisher(cls, f"echo_out/{name}", QOS)
            self.create_subscription(cls, f"echo_in/{name}", pub.publish, QOS)
        for name in SERVICES:
            srv = getattr(srvs, name)
            self.create_service(srv, f"echo_srv/{name}", self._answer(srv))
        self.get_logger().info("echo ready")

    @staticmethod
    def _answer(srv: Any) -> Any:
        def handle(request: Any, response: Any) -> Any:
            return sample(srv.Response, seed_of(request))

        return handle


def main() -> None:
    rclpy.init()
    node = Echo()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
