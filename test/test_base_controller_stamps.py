"""Process level: one odometry message stamped far ahead, or odometry whose time starts
again (a restarted driver), must not leave the installed base_controller without odometry."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from conftest import Probe, Processes, wait_until
from nav_msgs.msg import Odometry
from oval_interfaces.srv import ExecuteAction
from std_msgs.msg import Header
from test_base_controller_node import Rig, _call, private_domain, rig  # noqa: F401

from oval_ros.ros_convert import stamp_to_seconds


def test_a_far_future_odometry_stamp_is_refused(
    rig: Rig, probe: Probe, processes: Processes  # noqa: F811
) -> None:
    now = probe.node.get_clock().now().to_msg()
    poisoned = Odometry(header=Header(stamp=Time(sec=now.sec + 1_000_000), frame_id="odom"))
    poisoned.pose.pose.orientation.w = 1.0
    rig.base.pub_odom.publish(poisoned)
    assert probe.wait(lambda: "dropped input (odom_bad_stamp)" in processes.log_text(
        "base_controller"), 10), processes.log_text("base_controller")
    # Without the refusal every later (genuine) message would be "out of order" and the
    # action would fail for stale odometry.
    turned = _call(probe, rig.client, ExecuteAction.Request.TURN_LEFT)
    assert turned.success and not turned.collided, turned.message
    assert stamp_to_seconds(turned.stamp) < now.sec + 10


def test_odometry_time_starting_again_clears_the_history(
    rig: Rig, probe: Probe, processes: Processes  # noqa: F811
) -> None:
    # An old stamp, as from a driver that restarted with its clock at zero: the history is
    # cleared (said in the log) and the genuine stream that follows is taken again.
    restarted = Odometry(header=Header(stamp=Time(sec=5), frame_id="odom"))
    restarted.pose.pose.orientation.w = 1.0
    rig.base.pub_odom.publish(restarted)
    assert probe.wait(lambda: "odometry history cleared" in processes.log_text(
        "base_controller"), 10), processes.log_text("base_controller")
    # An action sent before the next genuine message is refused for stale odometry (the
    # newest sample is the restarted one): rightly. The genuine stream is taken again.
    answers = []

    def turned() -> bool:
        answers.append(_call(probe, rig.client, ExecuteAction.Request.TURN_RIGHT))
        return bool(answers[-1].success)

    assert wait_until(turned, 10, lambda: probe.wait(lambda: False, 0.1)), answers[-1].message
    assert not answers[-1].collided
    assert all("old at the start" in a.message for a in answers[:-1]), answers
