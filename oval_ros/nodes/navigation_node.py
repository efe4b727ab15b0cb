"""``navigation`` node: goals by service and by action, wired to the goal runner.

A goal (open-vocabulary text) comes in through the ``navigation/request_goal`` service or
the ``navigation/find_object`` action (FindObject); both go through one acceptance rule, so
one goal runs at a time and an empty, over-long, unprintable or junk goal is refused (the
service answers the reason; the action's goal callback rejects and the reason is logged).
``navigation/cancel`` and an action cancel request end the running goal alike ("cancelled").
The action gets feedback whenever ``navigation/status`` is published and a result when the
goal ends: "stopped" succeeds the goal handle, a cancel request cancels it, anything else
aborts it.

The ROS-free parts: :mod:`oval_ros.navigation.navigator` (inputs, starting a goal),
:mod:`~oval_ros.navigation.goal_runner` (a goal's life, frame synchronisation),
:mod:`~oval_ros.navigation.goal_report` (what is reported) and
:mod:`~oval_ros.navigation.tunables` (the runtime parameters). This node converts what
arrives (:mod:`oval_ros.nodes.navigation_inputs`), turns the runner's commands into
``memory/query`` and ``action_service`` calls (ExecuteAction: the simulator's ``sim/step``,
or a real base's ``base_controller/execute``; in continuous mode motions go to the base's
``FollowPath`` action through :mod:`oval_ros.nodes.navigation_motion`) and publishes status,
feedback, result and markers; nothing blocks an executor thread.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, TypeVar

from oval_interfaces.action import FindObject
from oval_interfaces.msg import NavigationStatus
from oval_interfaces.srv import ExecuteAction, QueryMemory, RejectMemoryEntry, RequestGoal
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.client import Client
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from oval_ros import qos
from oval_ros import ros_convert as rc
from oval_ros.goals.labels import LabelConfig, LabelPreprocessor
from oval_ros.mapping.obstacle_map import ObstacleMapConfig
from oval_ros.memory.entry import EvidenceConfig
from oval_ros.navigation import goal_runner as gr
from oval_ros.navigation import tunables
from oval_ros.navigation.acceptance import ACCEPTED, RunningGoal
from oval_ros.navigation.goal_report import GoalReport, report_of
from oval_ros.navigation.navigator import CallbackReporter, Navigator, NavigatorSetup
from oval_ros.navigation.searched import SearchedConfig, searched_config
from oval_ros.navigation.vision_endpoint import VisionEndpointConfig
from oval_ros.node_kit import runtime_params as rp
from oval_ros.node_kit.common import DropCounter, guard_callback, guard_service, run_node
from oval_ros.node_kit.goal_action import End, GoalAction
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.shared_params import declare_shared_rule
from oval_ros.node_kit.stamp_params import declare_max_future, declare_sync_slop
from oval_ros.nodes.navigation_inputs import NavigationInputs
from oval_ros.nodes.navigation_motion import MotionLink

MOTION_MODES = ("discrete", "continuous")

T = TypeVar("T")


@dataclass
class _Goal:
    """The running goal: its runner, and for an action goal its handle."""

    runner: gr.GoalRunner
    handle: ServerGoalHandle | None = None  # when it came through navigation/find_object
    # Set to the FindObject result when the goal ends (awaited by the action's execute).
    done: Future = field(default_factory=Future)
    query: Future | None = None  # the memory/query and action requests in flight
    action: Future | None = None
    reported_steps: int = 0  # continuous mode: the steps the status last reported


def _end(result: FindObject.Result, cancel_requested: bool) -> End:
    """"stopped" succeeds the goal handle, a cancel request cancels it; anything else, a
    cancel through navigation/cancel too (no cancel request), aborts it."""
    if result.outcome == "stopped":
        return End.SUCCEED
    return End.CANCELED if result.outcome == "cancelled" and cancel_requested else End.ABORT


class NavigationNode(Node):
    """ROS wiring around :class:`Navigator` and its goals' :class:`GoalRunner`."""

    def __init__(self) -> None:
        super().__init__("navigation")
        # Reentrant: a done-callback may run inline if its future is already done.
        self._lock = threading.RLock()
        self.drops = DropCounter(self)
        self.nav = self._declare_config()
        self._goal: _Goal | None = None

        loop = MutuallyExclusiveCallbackGroup()
        requests = MutuallyExclusiveCallbackGroup()
        self.inputs = NavigationInputs(self, self.nav, self._lock, self.drops, self._advance,
                                       self._map_frame)
        self.inputs.subscribe(self._reliable, self._use_vision_endpoint, loop)
        action = self.nav.setup.action_service
        self._step = self.create_client(ExecuteAction, action, callback_group=loop)
        self._motion = MotionLink(self, self._follow_action, self._lock, self.drops,
                                  self._advance, self._reliable, loop) \
            if self._continuous else None
        self._query = self.create_client(QueryMemory, "memory/query", callback_group=loop)
        self._reject = self.create_client(RejectMemoryEntry, "memory/reject", callback_group=loop)
        self._status = self.create_publisher(NavigationStatus, "navigation/status", qos.LATCHED)
        self._markers = self.create_publisher(MarkerArray, "navigation/markers", qos.LATCHED)
        self.create_service(RequestGoal, "navigation/request_goal", guard_service(
            self.drops, "navigation/request_goal", self._on_request), callback_group=requests)
        self.create_service(Trigger, "navigation/cancel", guard_service(
            self.drops, "navigation/cancel", self._on_cancel), callback_group=requests)
        self._action = GoalAction[_Goal](
            self, FindObject, "navigation/find_object", accept=self._on_action_goal,
            attach=self._attach, cancel=self._on_action_cancel, end=_end,
            missing=lambda: FindObject.Result(outcome="error", message="goal not found"),
            callback_group=requests)
        # Inputs and answers advance the runner; the timer only serves its deadlines and
        # starts accepted goals. On the steady clock: with use_sim_time a node-clock timer
        # stops with /clock, and a simulator waiting for the next action never ticks it.
        self.create_timer(0.05, guard_callback(self.drops, "goal timer", self._advance),
                          callback_group=loop,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._params.seal()
        self._publish(GoalReport(message="idle"))

    # -- parameters -------------------------------------------------------------------
    def _declare_config(self) -> Navigator:
        """Declare every parameter (in the order docs/parameters.md lists them); the
        navigator they configure."""
        self._params = params = rp.RuntimeParameters(self)
        fixed = partial(rp.fixed, self)
        seed = fixed("seed", 0, "agent seed (each goal: seed*100003 + goal index)",
                     "goals are numbered from the start, so a run is reproducible", 0, 2**31 - 1)
        params.declare("max_goal_length", 64, "longer goals are refused", 1, 1024)
        labels = params.bind(
            ["max_goal_length"],
            lambda v: LabelPreprocessor(LabelConfig(max_length=v["max_goal_length"])),
            partial(self._set_nav, "labels"))
        action_service = fixed("action_service", "sim/step", "ExecuteAction-type service that "
                               "executes discrete actions (sim/step, or a real base's "
                               "base_controller/execute)", "its client is made at start")
        mode = fixed("motion_mode", "discrete", "discrete: the paper's actions through "
                     "action_service; continuous: planned paths to the base's FollowPath "
                     "action while perceiving (a velocity-driven base)",
                     "it decides which clients are made at start")
        if mode not in MOTION_MODES:
            raise ValueError(f"parameter motion_mode must be one of {MOTION_MODES}, "
                             f"got {mode!r}")
        self._continuous = mode == "continuous"
        self._follow_action = fixed("follow_path_action", "base_controller/follow_path",
                                    "FollowPath action of the base (continuous mode)",
                                    "its client is made at start")
        self._reliable = fixed("reliable_sensors", False, "receive sensor streams reliably "
                               "(reproducible runs) instead of best effort", rp.QOS_FIXED)
        max_future, sync_slop = declare_max_future(self), declare_sync_slop(self)
        self._map_frame = fixed("map_frame", "map", "frame of map and poses", rp.SHARED_FRAMES)
        resolution = fixed("map_resolution", 0.05, "the mapping node's cell size (m); float32 "
                           "map resolutions are snapped to it",
                           "the mapping node's resolution, read-only there", 0.01, 1.0)
        robot = declare_robot(self)
        margin = fixed("inflation_margin", 0.0, "the planner keeps robot.radius plus this "
                       "from obstacles (m): localisation error",
                       "the mirror's obstacle map is built with it at start", 0.0, 1.0)
        # The mirror answers the agent's memory queries: the same rule as the memory node.
        shared = declare_shared_rule(self)
        endpoint = "the vision endpoint's client is made at start"
        vision = VisionEndpointConfig(
            base_url=fixed("vlm_base_url", "", "OpenAI-compatible vision endpoint for phi "
                           "('' = env OVAL_VLM_BASE_URL)", endpoint),
            model=fixed("vlm_model", "", "vision model ('' = env OVAL_VLM_MODEL)", endpoint),
            timeout=fixed("vlm_timeout", 30.0, "endpoint timeout (s)", endpoint, 0.1, 600.0))
        self._use_vision_endpoint = use_vision = fixed(
            "use_vision_endpoint", False, "phi from the vision endpoint (falls back to "
            "detections)", "it decides whether the colour image is subscribed at all")
        for t in tunables.TUNABLE:
            params.declare(*t, rp.AT_ONCE if t.name in tunables.RUNNER else tunables.NEXT_GOAL)
        runner = params.bind(tunables.RUNNER, tunables.runner_config, self._set_runner_config)
        agent = params.bind(tunables.AGENT,
                            lambda v: tunables.agent_config(v, use_vision, vision, robot,
                                                            self._continuous),
                            partial(self._set_nav, "agent_config"))
        map_config = ObstacleMapConfig(resolution=resolution, robot_radius=robot.radius + margin)
        evidence = EvidenceConfig(rejection_factor=shared.rejection_factor)
        box = fixed("min_box_fraction", SearchedConfig.min_box_fraction, "the smallest box, "
                    "as a fraction of the image, that the detector names reliably: sets how "
                    "close a place must have been seen to count as searched for a goal's size",
                    "the searched-area layer is made at start with it", 1e-5, 0.5)
        setup = NavigatorSetup(robot, map_config, shared.query(), evidence, seed, action_service,
                               round(max_future * 1e9), round(sync_slop * 1e9),
                               searched_config(robot, box))
        logger = self.get_logger()
        reporter = CallbackReporter(logger.info, logger.warn, self.drops.drop)
        return Navigator(setup, reporter, self._request_rejection, labels, runner, agent)

    def _set_nav(self, name: str, value: object) -> None:
        """A runtime parameter's new object, for the goals to come."""
        with self._lock:
            setattr(self.nav, name, value)

    def _set_runner_config(self, config: gr.RunnerConfig) -> None:
        """New timeouts, for the running goal too."""
        with self._lock:
            self.nav.runner_config = config
            if self._goal is not None:
                self._goal.runner.reconfigure(config)

    # -- requests ---------------------------------------------------------------------
    def _try_accept(self, text: str, synonyms: Sequence[str], group: str) -> _Goal | str:
        """The one acceptance rule of the service and the action: the new goal, or why not."""
        with self._lock:
            running = (RunningGoal(self._goal.runner.text, self._goal.runner.goal_id)
                       if self._goal is not None else None)
            runner = self.nav.accept(text, synonyms, group, running, time.monotonic())
            if isinstance(runner, gr.GoalRunner):
                self._goal = _Goal(runner)
                return self._goal
        self.get_logger().warn(runner)
        return runner

    def _on_request(
        self, request: RequestGoal.Request, response: RequestGoal.Response
    ) -> RequestGoal.Response:
        goal = self._try_accept(request.goal, request.synonyms, request.group)
        if isinstance(goal, str):
            response.accepted, response.reason = False, goal
        else:
            response.accepted, response.reason = True, ACCEPTED
            response.goal_id = goal.runner.goal_id
        return response

    def _on_action_goal(self, request: FindObject.Goal) -> _Goal | None:
        goal = self._try_accept(request.goal, request.synonyms, request.group)
        return None if isinstance(goal, str) else goal

    def _attach(self, goal: _Goal, handle: ServerGoalHandle) -> Future:
        with self._lock:
            goal.handle = handle
        return goal.done

    def _on_action_cancel(self, handle: ServerGoalHandle) -> bool:
        with self._lock:
            goal = self._goal
            if goal is None or goal.handle is None or goal.handle != handle:
                return False  # over already, or not the running goal
            goal.runner.cancel()
        return True

    def _on_cancel(self, _: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            if self._goal is None:
                response.success, response.message = False, "no goal is running"
            else:
                self._goal.runner.cancel()
                response.success = True
                response.message = f"cancelling {self._goal.runner.goal_id}"
        return response

    def _request_rejection(self, entry_id: int, terms: Sequence[str]) -> None:
        self._reject.call_async(RejectMemoryEntry.Request(
            id=entry_id, goal=terms[0], synonyms=list(terms[1:])))

    # -- the runner's commands --------------------------------------------------------
    def _advance(self) -> None:
        """Let the running goal's runner act on what changed (or on its deadlines)."""
        with self._lock:
            goal = self._goal
            if goal is None:
                return
            runner = goal.runner
            ready = runner.needs_query_service and self._query.service_is_ready()
            command = runner.tick(time.monotonic(), ready)
            if command is not None:
                self._execute_command(goal, command)
            elif self._continuous and runner.steps != goal.reported_steps and not runner.done:
                self._publish(report_of(runner), goal)  # a decision that kept the motion
                goal.reported_steps = runner.steps

    def _execute_command(self, goal: _Goal, command: gr.Command) -> None:
        runner = goal.runner
        if isinstance(command, gr.SendQuery):  # a retry withdraws the unanswered one
            goal.query = self._call(self._query, goal.query, QueryMemory.Request(
                goal=command.goal, synonyms=list(command.synonyms)), "memory/query answer",
                rc.query_answer, runner.on_query_answer)
        elif isinstance(command, gr.SendAction):  # a lost one's answer is ignored
            goal.action = self._call(self._step, goal.action, ExecuteAction.Request(
                action=int(command.action)), "action answer", rc.step_answer,
                runner.on_step_answer)
            if command.counted:
                self._publish(report_of(runner), goal)
        elif isinstance(command, gr.SendMotion):
            if self._motion is None:  # the agent is configured from motion_mode: never
                runner.on_motion_answer(gr.MotionAnswer(False, "a motion in discrete mode"))
            else:
                self._motion.send(runner, command.motion)
            self._publish(report_of(runner), goal)
            goal.reported_steps = runner.steps
        elif isinstance(command, gr.Finish):
            self._finish(goal, command)

    def _call(self, client: Client, pending: Future | None, request: Any, where: str,
              convert: Callable[[Any], T], take: Callable[[T], None]) -> Future:
        """Send ``request`` (``pending`` withdrawn when unanswered); its answer, converted,
        goes to ``take``."""
        if pending is not None and not pending.done():
            client.remove_pending_request(pending)
        future = client.call_async(request)
        future.add_done_callback(guard_callback(self.drops, where,
                                                partial(self._on_answer, convert, take)))
        return future

    def _on_answer(self, convert: Callable[[Any], T], take: Callable[[T], None],
                   future: Future) -> None:
        """A service's answer (None when the call was cancelled or raised) into its runner,
        which then acts."""
        try:
            response = future.result()
        except Exception as err:  # the client's exception, whatever it is
            self.get_logger().warn(f"service call failed: {err}")
            response = None
        answer = convert(response)
        with self._lock:
            take(answer)
            self._advance()

    def _finish(self, goal: _Goal, command: gr.Finish) -> None:
        self._goal = None
        if self._motion is not None:
            self._motion.stop()
        runner, outcome = goal.runner, command.outcome.value
        report = report_of(runner, command.message, outcome)
        self._publish(report, goal)
        goal.done.set_result(rc.report_to_msg(report, FindObject.Result))
        self.get_logger().info(f"goal {runner.goal_id} ({runner.text!r}) done: {outcome}; "
                               f"{runner.steps} steps, {runner.path_length:.2f} m")

    def destroy_node(self) -> None:
        """Shutdown (Ctrl-C) cancels the base's path in flight: a base left following it
        would drive on with nobody watching the goal."""
        with self._lock:
            if self._motion is not None:
                self._motion.stop()
        super().destroy_node()

    # -- output -----------------------------------------------------------------------
    def _publish(self, report: GoalReport, goal: _Goal | None = None) -> None:
        """Publish the status (and the markers of a running episode) and, for an action
        goal, the same as its feedback."""
        msg = rc.report_to_msg(report, NavigationStatus)
        msg.header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self._map_frame)
        # The markers are for people (rviz, a recording, oval_mission's report) only.
        if report.path is not None and self._markers.get_subscription_count():
            self._markers.publish(rc.goal_markers(msg.header, report.target, report.path))
        self._status.publish(msg)
        if goal is not None and goal.handle is not None:
            goal.handle.publish_feedback(rc.report_to_msg(report, FindObject.Feedback))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros navigation``."""
    # Single-threaded: every callback is short and non-blocking (the action's execute is a
    # coroutine), and rclpy 7.1's MultiThreadedExecutor stalled for seconds handing the same
    # ready tasks out again (ros2/rclpy#1452): 54 of 727 steps took over 1 s.
    run_node(NavigationNode, args)
