"""``navigation`` node: goals by service and by action, wired to the goal runner.

A goal (open-vocabulary text) comes in through the ``navigation/request_goal`` service or
the ``navigation/find_object`` action (FindObject); both go through one acceptance rule, so
one goal runs at a time and an empty, over-long, unprintable or junk goal is refused (the
service answers the reason; the action's goal callback rejects and the reason is logged).
``navigation/cancel`` and an action cancel request end the running goal alike ("cancelled").
The action gets feedback whenever ``navigation/status`` is published and a result when the
goal ends: "stopped" succeeds the goal handle, a cancel request cancels it, anything else
aborts it.

The goal's life and the frame synchronisation are :mod:`oval_ros.navigation.goal_runner`'s
(no ROS): this node converts what arrives into it (detections, camera pose and image by
stamp; map, frontiers and memory into the mirror world view), turns its commands into
service calls — ``memory/query``, and the discrete actions through the service named by
``action_service`` (ExecuteAction: ``sim/step`` of the simulator, default, or a real
base's ``base_controller/execute``) — and publishes status, feedback, result and markers. The
runner is advanced after every input and answer (done-callbacks) and on a slow timer for
its deadlines; nothing blocks an executor thread.

Parameters: timeouts, the goal length limit and Algorithm 1's tunables may be set at
runtime (:mod:`oval_ros.node_kit.runtime_params`: validated; timeouts and the limit apply at
once, the agent's configuration from the next goal); the others are read-only, each saying
why.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.action import FindObject
from oval_interfaces.msg import Detections, FrontierArray, MemoryEntryArray, NavigationStatus
from oval_interfaces.srv import ExecuteAction, QueryMemory, RejectMemoryEntry, RequestGoal
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import ColorRGBA, Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from oval_ros import qos
from oval_ros.goals.labels import LabelCheck, LabelConfig, LabelPreprocessor
from oval_ros.goals.parsing import parse_goal
from oval_ros.goals.synonyms import LexiconLayer
from oval_ros.mapping.obstacle_map import ObstacleMapConfig, OccupancyExport
from oval_ros.mapping.scoring import Choice, CooccurrenceTable, ScoringConfig
from oval_ros.memory.entry import EvidenceConfig
from oval_ros.memory.feed import MemoryFeed
from oval_ros.navigation.agent import (
    AgentConfig,
    AgentRun,
    FrontierPolicy,
    OvalAgent,
    episode_seed,
)
from oval_ros.navigation.goal_runner import (
    CameraPose,
    Command,
    Finish,
    FrameSync,
    GoalRunner,
    QueryAnswer,
    RunnerConfig,
    SendAction,
    SendQuery,
    StepAnswer,
)
from oval_ros.navigation.lifelong import LifelongState
from oval_ros.navigation.percept import TargetKind
from oval_ros.navigation.verification import VerificationConfig
from oval_ros.navigation.vision_endpoint import VisionEndpointConfig
from oval_ros.navigation.world_view import MirrorWorldView
from oval_ros.node_kit.common import DropCounter, guard_callback, guard_service, run_node
from oval_ros.node_kit.robot_params import declare_robot
from oval_ros.node_kit.runtime_params import (
    AT_ONCE,
    QOS_FIXED,
    SHARED_FRAMES,
    RuntimeParameters,
    fixed,
)
from oval_ros.node_kit.shared_params import declare_shared_rule
from oval_ros.node_kit.stamp_params import declare_max_future, declare_sync_slop
from oval_ros.ros_convert import (
    ConversionError,
    camera_info_to_intrinsics,
    color_to_rgb,
    msg_to_detections,
    msg_to_frontiers,
    msg_to_occupancy,
    msg_to_update,
    pose_to_matrix,
    stamp_to_ns,
)

S = NavigationStatus
# The agent's phases as status states; "done" only ends a goal.
STATES = {
    "idle": S.STATE_IDLE, "looking_around": S.STATE_LOOKING_AROUND,
    "going_to_candidate": S.STATE_GOING_TO_CANDIDATE, "verifying": S.STATE_VERIFYING,
    "exploring": S.STATE_EXPLORING, "random_walk": S.STATE_RANDOM_WALK, "done": S.STATE_DONE,
}
# Parameters that may change at runtime: (name, default, description, low, high); the
# ranges are the descriptors' (rclpy enforces them), the rest is validated by building the
# configurations from them (RuntimeParameters).
TUNABLE: tuple[tuple[str, Any, str, float | None, float | None], ...] = (
    ("sync_timeout", 10.0, "wait at most this long for the map, frontiers and memory of a "
     "frame (s)", 0.1, 600.0),
    ("step_timeout", 30.0, "answer timeout of the action service and memory/query (s)",
     0.1, 600.0),
    ("query_retry", 3.0, "memory/query is sent again when unanswered this long (s)",
     0.1, 600.0),
    ("action_retry", 10.0, "an action unanswered this long is followed by a STOP (no-op) "
     "that fetches the current frame; actions are never resent (s)", 0.1, 600.0),
    ("a_d", 1.0, "A_d, weight of the distance term o_d", 0.0, 100.0),
    ("a_s", 0.5, "A_s, weight of the semantic term o_s", 0.0, 100.0),
    ("a_f", 1.0, "A_f, weight of the footprint term o_f", 0.0, 100.0),
    ("sigma_d", 1.0, "sigma of o_d's kernel (m)", 0.01, 100.0),
    ("sigma_s", 1.0, "sigma of o_s's kernel (m)", 0.01, 100.0),
    ("sigma_f", 1.0, "sigma of o_f's kernel (m)", 0.01, 100.0),
    ("d_th", 5.0, "o_d is 0 beyond this distance (m)", 0.0, 1000.0),
    ("use_distance", True, "use o_d", None, None),
    ("use_semantic", True, "use o_s", None, None),
    ("use_footprint", True, "use o_f", None, None),
    ("frontier_choice", "argmax", "argmax or softmax", None, None),
    ("softmax_temperature", 0.1, "softmax temperature", 1e-3, 100.0),
    ("max_steps", 500, "step budget per goal", 1, 100000),
    ("look_around_turns", 12, "30-degree turns of a look-around", 0, 36),
    ("goal_radius", 0.7, "a candidate is reached within this distance (m)", 0.05, 5.0),
    ("target_step_cap", 150, "steps before a target is given up", 1, 100000),
    ("frontier_policy", "score", "score (OVAL) or nearest", None, None),
    ("use_verification", True, "verify before STOP", None, None),
    ("omega", 0.5, "S = omega*phi + (1-omega)*C", 0.0, 1.0),
    ("verify_threshold", 0.4, "STOP iff S >= this", 0.0, 1.0),
    ("verify_min_phi", 0.2, "STOP also needs phi >= this (0 = the paper's rule: S alone)",
     0.0, 1.0),
    ("verify_look_down", True, "an entry in none of the 12 views is looked at again with "
     "the camera tilted down (LOOK_DOWN / LOOK_UP; false for a camera that cannot tilt)",
     None, None),
)
# The goal runner's: applied at once, to the running goal too; the others configure the
# agent, built per goal.
RUNNER = frozenset({"sync_timeout", "step_timeout", "query_retry", "action_retry"})
NEXT_GOAL = "applies from the next goal"


def runner_config(values: Mapping[str, Any]) -> RunnerConfig:
    """The goal runner's timeouts from parameter values."""
    return RunnerConfig(sync_timeout=float(values["sync_timeout"]),
                        step_timeout=float(values["step_timeout"]),
                        query_retry=float(values["query_retry"]),
                        action_retry=float(values["action_retry"]))


def agent_config(values: Mapping[str, Any], use_vision_endpoint: bool,
                 endpoint: VisionEndpointConfig) -> AgentConfig:
    """Algorithm 1's configuration from parameter values (ValueError when one is invalid)."""
    v = values
    scoring = ScoringConfig(
        a_d=v["a_d"], a_s=v["a_s"], a_f=v["a_f"], sigma_d=v["sigma_d"], sigma_s=v["sigma_s"],
        sigma_f=v["sigma_f"], d_th=v["d_th"], use_distance=v["use_distance"],
        use_semantic=v["use_semantic"], use_footprint=v["use_footprint"],
        choice=Choice(v["frontier_choice"]), temperature=v["softmax_temperature"])
    return AgentConfig(
        max_steps=v["max_steps"], look_around_turns=v["look_around_turns"],
        goal_radius=v["goal_radius"], target_step_cap=v["target_step_cap"],
        frontier_policy=FrontierPolicy(v["frontier_policy"]), scoring=scoring,
        use_verification=v["use_verification"],
        verification=VerificationConfig(
            omega=v["omega"], threshold=v["verify_threshold"], min_phi=v["verify_min_phi"],
            look_down=v["verify_look_down"], use_vision_endpoint=use_vision_endpoint,
            endpoint=endpoint))


class _Reporter:
    """The runner's log lines and drops, into the node's logger and drop counter."""

    def __init__(self, node: Node, drops: DropCounter) -> None:
        self._logger = node.get_logger()
        self._drops = drops

    def info(self, text: str) -> None:
        """Log at info level."""
        self._logger.info(text)

    def warn(self, text: str) -> None:
        """Log a warning."""
        self._logger.warn(text)

    def drop(self, reason: str, detail: str) -> None:
        """Count (and throttled, log) a refused or degraded input."""
        self._drops.drop(reason, detail)


@dataclass
class _Goal:
    """The running goal: its runner, and for an action goal its handle."""

    runner: GoalRunner
    # The action goal handle, when the goal came through navigation/find_object.
    handle: ServerGoalHandle | None = None
    # Set to the FindObject result when the goal ends (awaited by the action's execute).
    done: Future = field(default_factory=Future)
    # The memory/query and action requests in flight (a retry withdraws the unanswered).
    query: Future | None = None
    action: Future | None = None


class NavigationNode(Node):
    """ROS wiring around :class:`GoalRunner` and :class:`FrameSync`."""

    def __init__(self) -> None:
        super().__init__("navigation")
        # Reentrant: a done-callback may run inline if its future is already done.
        self._lock = threading.RLock()
        self._declare_config()
        self.drops = DropCounter(self)
        self._reporter = _Reporter(self, self.drops)
        self.feed = MemoryFeed()
        self.frames = FrameSync(self._reporter,
                                max_future_ns=round(self._max_future * 1e9), robot=self._robot,
                                slop_ns=round(self._sync_slop * 1e9))
        self.view = MirrorWorldView(self._map_config, self._request_rejection,
                                    self._query_config, self._evidence)
        self.lifelong = LifelongState()
        self.table = CooccurrenceTable.load()
        self._lexicon = LexiconLayer()
        self._goal: _Goal | None = None
        self._goals_started = 0
        # Action goals accepted by the goal callback, keyed by id() of their request until
        # the handle exists, then by goal UUID until the execute callback takes them.
        self._unclaimed: dict[int, _Goal] = {}
        self._claimed: dict[bytes, _Goal] = {}

        loop = MutuallyExclusiveCallbackGroup()
        requests = MutuallyExclusiveCallbackGroup()
        sensor_qos = qos.sensor_subscription(self._reliable)
        # Every callback behind the last-resort guard (oval_ros.node_kit.common): what the
        # checks miss is counted and dropped (or answered as failed), the node keeps running.
        inputs: list[tuple[type, str, Callable[[Any], None], Any]] = [
            (OccupancyGrid, "map", self._on_map, qos.LATCHED),
            (FrontierArray, "frontiers", self._on_frontiers, qos.LATCHED),
            (MemoryEntryArray, "memory/entries", self._on_memory, qos.LATCHED),
            (MemoryEntryArray, "memory/changes", self._on_memory, qos.CHANGES),
            (Detections, "detections", self._on_detections, sensor_qos),
            (PoseStamped, "camera/pose", self._on_pose, sensor_qos),
            (CameraInfo, "camera/camera_info", self._on_info, sensor_qos)]
        if self._use_vision_endpoint:
            inputs.append((Image, "camera/color/image_raw", self._on_rgb, sensor_qos))
        for cls, topic, callback, profile in inputs:
            self.create_subscription(cls, topic, guard_callback(self.drops, topic, callback),
                                     profile, callback_group=loop)
        self._step = self.create_client(ExecuteAction, self._action_service, callback_group=loop)
        self._query = self.create_client(QueryMemory, "memory/query", callback_group=loop)
        self._reject = self.create_client(RejectMemoryEntry, "memory/reject",
                                          callback_group=loop)
        self._pub_status = self.create_publisher(NavigationStatus, "navigation/status",
                                                 qos.LATCHED)
        self._pub_markers = self.create_publisher(MarkerArray, "navigation/markers",
                                                  qos.LATCHED)
        self.create_service(RequestGoal, "navigation/request_goal", guard_service(
            self.drops, "navigation/request_goal", self._on_request), callback_group=requests)
        self.create_service(Trigger, "navigation/cancel", guard_service(
            self.drops, "navigation/cancel", self._on_cancel), callback_group=requests)
        self._action_server = ActionServer(
            self, FindObject, "navigation/find_object", self._execute,
            goal_callback=self._on_action_goal, handle_accepted_callback=self._on_accepted,
            cancel_callback=self._on_action_cancel, callback_group=requests)
        # Inputs and answers advance the runner; the timer only serves its deadlines and
        # starts accepted goals. On the steady clock: with use_sim_time a node-clock timer
        # stops with /clock, and a simulator waiting for the next action never ticks it.
        self.create_timer(0.05, guard_callback(self.drops, "goal timer", self._advance),
                          callback_group=loop,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._params.seal()
        self._publish_status(S.STATE_IDLE, "idle")

    # -- parameters -------------------------------------------------------------------
    def _declare_config(self) -> None:
        d = self
        self._params = params = RuntimeParameters(d)
        self._seed = fixed(d, "seed", 0, "agent seed (each goal: seed*100003 + goal index)",
                           "goals are numbered from the start, so a run is reproducible",
                           0, 2**31 - 1)
        params.declare("max_goal_length", 64, "longer goals are refused", 1, 1024)
        self._labels = params.bind(
            ["max_goal_length"],
            lambda v: LabelPreprocessor(LabelConfig(max_length=v["max_goal_length"])),
            partial(setattr, self, "_labels"))
        self._action_service = fixed(d, "action_service", "sim/step", "ExecuteAction-type "
                                     "service that executes discrete actions (sim/step, "
                                     "or a real base's base_controller/execute)",
                                     "its client is made at start")
        self._reliable = fixed(d, "reliable_sensors", False, "receive sensor streams "
                               "reliably (reproducible runs) instead of best effort",
                               QOS_FIXED)
        self._max_future = declare_max_future(d)
        self._sync_slop = declare_sync_slop(d)
        self._map_frame = fixed(d, "map_frame", "map", "frame of map and poses",
                                SHARED_FRAMES)
        resolution = fixed(d, "map_resolution", 0.05, "the mapping node's cell size (m); "
                           "float32 map resolutions are snapped to it",
                           "the mapping node's resolution, read-only there", 0.01, 1.0)
        self._robot = declare_robot(d)
        margin = fixed(d, "inflation_margin", 0.0, "the planner keeps robot.radius plus "
                       "this from obstacles (m): localisation error",
                       "the mirror's obstacle map is built with it at start", 0.0, 1.0)
        self._map_config = ObstacleMapConfig(resolution=resolution,
                                             robot_radius=self._robot.radius + margin)
        # The mirror answers the agent's memory queries: the same rule as the memory node.
        shared = declare_shared_rule(d)
        self._query_config = shared.query()
        self._evidence = EvidenceConfig(rejection_factor=shared.rejection_factor)
        endpoint = "the vision endpoint's client is made at start"
        self._endpoint = VisionEndpointConfig(
            base_url=fixed(d, "vlm_base_url", "", "OpenAI-compatible vision endpoint for "
                           "phi ('' = env OVAL_VLM_BASE_URL)", endpoint),
            model=fixed(d, "vlm_model", "", "vision model ('' = env OVAL_VLM_MODEL)",
                        endpoint),
            timeout=fixed(d, "vlm_timeout", 30.0, "endpoint timeout (s)", endpoint,
                          0.1, 600.0),
        )
        self._use_vision_endpoint = fixed(d, "use_vision_endpoint", False, "phi from the "
                                          "vision endpoint (falls back to detections)",
                                          "it decides whether the colour image is "
                                          "subscribed at all")
        for name, default, description, low, high in TUNABLE:
            params.declare(name, default, description, low, high,
                           AT_ONCE if name in RUNNER else NEXT_GOAL)
        self._runner_config = params.bind(RUNNER, runner_config, self._set_runner_config)
        self._agent_config = params.bind(
            {name for name, *_ in TUNABLE} - RUNNER,
            lambda v: agent_config(v, self._use_vision_endpoint, self._endpoint),
            partial(setattr, self, "_agent_config"))

    def _set_runner_config(self, config: RunnerConfig) -> None:
        """New timeouts, for the running goal too."""
        with self._lock:
            self._runner_config = config
            if self._goal is not None:
                self._goal.runner.reconfigure(config)

    # -- inputs -----------------------------------------------------------------------
    def _clock_ns(self) -> int:
        """The node's clock (/clock with use_sim_time): what input stamps are checked
        against (0 before the first /clock)."""
        return int(self.get_clock().now().nanoseconds)

    def _on_map(self, msg: OccupancyGrid) -> None:
        try:
            occ = msg_to_occupancy(msg)
        except ConversionError as err:
            self.drops.drop("bad_map", str(err))
            return
        res = self._map_config.resolution
        if abs(occ.resolution - res) < 1e-6:  # float32 on the wire
            occ = OccupancyExport(occ.data, occ.origin, res)
        self._part("map", msg.header, lambda: self.view.set_map(occ))

    def _on_frontiers(self, msg: FrontierArray) -> None:
        frontiers = msg_to_frontiers(msg)
        self._part("frontiers", msg.header, lambda: self.view.set_frontiers(frontiers))

    def _on_memory(self, msg: MemoryEntryArray) -> None:
        """A snapshot or a change of the memory: into the feed, which orders them; the
        mirror follows what the feed applied."""
        update, errors = msg_to_update(msg)
        for why in errors:
            self.drops.drop("bad_entry", why)
        with self._lock:
            if not self.frames.plausible(update.stamp, self._clock_ns(), "memory"):
                return
            applied = self.feed.offer(update)
            if not applied:
                return
            if any(u.full for u in applied):
                self.view.set_entries(list(self.feed.entries.values()))
            else:
                for u in applied:
                    self.view.update_entries(u.entries, u.removed)
            self.frames.add_part("memory", self.feed.stamp, self._clock_ns())
            self._advance()

    def _part(self, name: str, header: Header, apply: Callable[[], None]) -> None:
        """Apply a map / frontiers / memory publication unless the sync refuses it."""
        with self._lock:
            if self.frames.add_part(name, stamp_to_ns(header.stamp), self._clock_ns()):
                apply()
            self._advance()

    def _on_detections(self, msg: Detections) -> None:
        detections = msg_to_detections(msg)
        with self._lock:
            self.frames.add_detections(stamp_to_ns(msg.header.stamp), detections,
                                       self._clock_ns())
            self._advance()

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self._map_frame:
            self.drops.drop("wrong_frame", f"camera pose in {msg.header.frame_id!r}")
            return
        try:
            pose = CameraPose.from_matrix(pose_to_matrix(msg.pose))
        except ConversionError as err:
            self.drops.drop("bad_pose", str(err))
            return
        with self._lock:
            self.frames.add_pose(stamp_to_ns(msg.header.stamp), pose, self._clock_ns())
            self._advance()

    def _on_rgb(self, msg: Image) -> None:
        try:
            rgb = color_to_rgb(msg)
        except ConversionError as err:
            self.drops.drop("bad_image", str(err))
            return
        with self._lock:
            self.frames.add_rgb(stamp_to_ns(msg.header.stamp), rgb, self._clock_ns())
            self._advance()

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            intrinsics = camera_info_to_intrinsics(msg)
        except ConversionError as err:
            self.drops.drop("bad_camera_info", str(err))
            return
        with self._lock:
            self.frames.set_camera(intrinsics.width, intrinsics.height)
            self._advance()

    # -- requests ---------------------------------------------------------------------
    def _try_accept(self, text: str, synonyms: Sequence[str], group: str) -> _Goal | str:
        """The one acceptance rule of the service and the action: the new goal, or why not.

        The goal must survive the label checks once parsed (what is left to search for),
        every synonym must pass them too, and no other goal may be running.
        """
        check = self._labels.check(text)
        if check.label is not None:  # what is left to search for once parsed
            head = parse_goal(text, self._lexicon.knows).head
            check = self._labels.check(head) if head else LabelCheck(
                None, "label_empty", "nothing to search for once articles and requests "
                "are stripped")
        with self._lock:
            if self._goal is not None:
                runner = self._goal.runner
                reason = (f"busy with goal {runner.text!r} ({runner.goal_id}); "
                          "cancel it first (navigation/cancel or the action's cancel)")
            elif check.label is None:
                reason = f"refused goal: {check.reason} {check.detail}".strip()
            elif not all(self._labels.check(s).label for s in synonyms):
                reason = "refused: a synonym is empty, too long or not printable"
            else:
                stripped = text.strip()
                runner = GoalRunner(
                    uuid.uuid4().hex[:12], stripped, list(synonyms), self.frames,
                    self._new_run, self._runner_config, self._reporter,
                    time.monotonic(), self._action_service)
                self._goal = _Goal(runner)
                self.lifelong.begin_goal(group or (self.lifelong.group or ""))
                return self._goal
        self.get_logger().warn(reason)
        return reason

    def _new_run(self, answer: QueryAnswer) -> AgentRun:
        """The agent's episode for the memory's resolution of the goal (the k-th goal:
        episode_seed(seed, k))."""
        agent = OvalAgent(self._agent_config, self.view, self.lifelong,
                          seed=episode_seed(self._seed, self._goals_started), table=self.table)
        self._goals_started += 1
        return AgentRun(agent, answer.terms[0], answer.terms[1:], answer.modifiers)

    def _on_request(
        self, request: RequestGoal.Request, response: RequestGoal.Response
    ) -> RequestGoal.Response:
        goal = self._try_accept(request.goal, request.synonyms, request.group)
        if isinstance(goal, str):
            response.accepted, response.reason = False, goal
        else:
            response.accepted, response.reason = True, "accepted"
            response.goal_id = goal.runner.goal_id
        return response

    def _on_action_goal(self, request: FindObject.Goal) -> GoalResponse:
        goal = self._try_accept(request.goal, request.synonyms, request.group)
        if isinstance(goal, str):
            return GoalResponse.REJECT
        with self._lock:  # the same request object comes back with the goal handle
            self._unclaimed[id(request)] = goal
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle: ServerGoalHandle) -> None:
        with self._lock:
            goal = self._unclaimed.pop(id(handle.request), None)
            if goal is not None:
                goal.handle = handle
                self._claimed[bytes(handle.goal_id.uuid)] = goal
        handle.execute()

    async def _execute(self, handle: ServerGoalHandle) -> FindObject.Result:
        """Wait (without a thread) for the goal's end and complete the handle by outcome."""
        with self._lock:
            goal = self._claimed.pop(bytes(handle.goal_id.uuid), None)
        if goal is None:  # cannot happen unless the server is driven from elsewhere
            handle.abort()
            return FindObject.Result(outcome="error", message="goal not found")
        result: FindObject.Result = await goal.done
        if result.outcome == "stopped":
            handle.succeed()
        elif result.outcome == "cancelled" and handle.is_cancel_requested:
            handle.canceled()
        else:  # cancelled through navigation/cancel: no cancel request, so it aborts
            handle.abort()
        return result

    def _on_action_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        with self._lock:
            goal = self._goal
            if goal is None or goal.handle is None or goal.handle != handle:
                return CancelResponse.REJECT  # over already, or not the running goal
            goal.runner.cancel()
        return CancelResponse.ACCEPT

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

    def _execute_command(self, goal: _Goal, command: Command) -> None:
        runner = goal.runner
        if isinstance(command, SendQuery):
            if goal.query is not None and not goal.query.done():
                self._query.remove_pending_request(goal.query)  # a retry: never answered
            future = goal.query = self._query.call_async(QueryMemory.Request(
                goal=command.goal, synonyms=list(command.synonyms)))
            future.add_done_callback(guard_callback(
                self.drops, "memory/query answer", partial(self._on_query_done, runner)))
        elif isinstance(command, SendAction):
            if goal.action is not None and not goal.action.done():
                self._step.remove_pending_request(goal.action)  # lost: its answer is ignored
            future = goal.action = self._step.call_async(
                ExecuteAction.Request(action=int(command.action)))
            future.add_done_callback(guard_callback(
                self.drops, "action answer", partial(self._on_step_done, runner)))
            if command.counted:
                self._publish_status(self._state_of(runner), "", goal)
        elif isinstance(command, Finish):
            self._finish(goal, command)

    def _on_query_done(self, runner: GoalRunner, future: Future) -> None:
        result = self._result_of(future)
        if result is None:
            answer = QueryAnswer(False, "memory/query failed without an answer")
        else:
            answer = QueryAnswer(bool(result.success), str(result.message),
                                 tuple(result.terms), tuple(result.synonym_sources),
                                 tuple(result.modifiers), bool(result.known))
        with self._lock:
            runner.on_query_answer(answer)
            self._advance()

    def _on_step_done(self, runner: GoalRunner, future: Future) -> None:
        result = self._result_of(future)
        if result is None:
            answer = StepAnswer(False, "the call failed without an answer")
        else:
            answer = StepAnswer(bool(result.success), str(result.message),
                                bool(result.collided), stamp_to_ns(result.stamp))
        with self._lock:
            runner.on_step_answer(answer)
            self._advance()

    def _result_of(self, future: Future) -> Any:
        """A service future's response, None when it was cancelled or raised."""
        try:
            return future.result()
        except Exception as err:  # the client's exception, whatever it is
            self.get_logger().warn(f"service call failed: {err}")
            return None

    @staticmethod
    def _state_of(runner: GoalRunner) -> int:
        agent = runner.agent
        return STATES.get(agent.phase if agent is not None else "idle", S.STATE_IDLE)

    def _finish(self, goal: _Goal, command: Finish) -> None:
        self._goal = None
        runner, outcome = goal.runner, command.outcome.value
        status = self._publish_status(S.STATE_DONE, command.message, goal, outcome)
        goal.done.set_result(FindObject.Result(
            outcome=outcome, stopped=outcome == "stopped", steps=status.steps,
            path_length=status.path_length, candidates_tried=status.candidates_tried,
            frontiers_tried=status.frontiers_tried, memory_used=status.memory_used,
            message=command.message, terms=status.terms, term_sources=status.term_sources,
            modifiers=status.modifiers, goal_known=status.goal_known))
        self.get_logger().info(f"goal {runner.goal_id} ({runner.text!r}) done: {outcome}; "
                               f"{runner.steps} steps, {runner.path_length:.2f} m")

    # -- output -----------------------------------------------------------------------
    def _publish_status(self, state: int, message: str, goal: _Goal | None = None,
                        outcome: str = "") -> NavigationStatus:
        """Publish the status and, for an action goal, the same as its feedback."""
        name = next(k for k, v in STATES.items() if v == state)
        msg = S(header=Header(stamp=self.get_clock().now().to_msg(), frame_id=self._map_frame),
                state=state, state_name=name, message=message, outcome=outcome)
        if goal is not None:
            runner = goal.runner
            msg.goal_id, msg.goal, msg.steps = runner.goal_id, runner.text, runner.steps
            msg.path_length = float(runner.path_length)
            msg.terms, msg.term_sources = runner.terms, runner.term_sources
            msg.modifiers, msg.goal_known = runner.modifiers, runner.known
            run, agent = runner.run, runner.agent
            if run is not None and run.outcome is not None:
                msg.candidates_tried = run.outcome.candidates_tried
                msg.frontiers_tried = run.outcome.frontiers_tried
                msg.memory_used = run.outcome.memory_used
                msg.steps = run.outcome.steps
            elif agent is not None:
                _, target, msg.candidates_tried, msg.frontiers_tried = agent.progress()
                self._publish_markers(msg.header, target, agent.current_path())
        self._pub_status.publish(msg)
        if goal is not None and goal.handle is not None:
            goal.handle.publish_feedback(FindObject.Feedback(
                state=msg.state, state_name=msg.state_name, steps=msg.steps,
                path_length=msg.path_length, candidates_tried=msg.candidates_tried,
                frontiers_tried=msg.frontiers_tried, terms=msg.terms,
                term_sources=msg.term_sources, modifiers=msg.modifiers,
                goal_known=msg.goal_known))
        return msg

    def _publish_markers(self, header: Header, target: Any,
                         path: list[tuple[float, float]]) -> None:
        if not self._pub_markers.get_subscription_count():
            return  # for people (rviz, a recording, oval_mission's report) only
        markers = MarkerArray(markers=[Marker(header=header, action=Marker.DELETEALL)])
        if len(path) > 1:
            line = Marker(header=header, ns="path", id=0, type=Marker.LINE_STRIP,
                          action=Marker.ADD, color=ColorRGBA(r=0.9, g=0.1, b=0.1, a=0.9))
            line.pose.orientation.w = 1.0
            line.scale.x = 0.04
            line.points = [Point(x=x, y=y, z=0.02) for x, y in path]
            markers.markers.append(line)
        if target is not None:
            m = Marker(header=header, ns="target", id=0, type=Marker.CYLINDER,
                       action=Marker.ADD)
            m.pose.position = Point(x=float(target.xy[0]), y=float(target.xy[1]), z=0.05)
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 0.3
            m.scale.z = 0.1
            candidate = target.kind is TargetKind.CANDIDATE
            m.color = ColorRGBA(r=1.0 if candidate else 0.2, g=0.4, b=0.0 if candidate else 1.0,
                                a=0.8)
            m.text = target.label
            markers.markers.append(m)
        self._pub_markers.publish(markers)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run oval_ros navigation``."""
    # Single-threaded: every callback is short and non-blocking (the action's execute is a
    # coroutine), and rclpy 7.1's MultiThreadedExecutor stalled for seconds handing the same
    # ready tasks out again (ros2/rclpy#1452): 54 of 727 steps took over 1 s.
    run_node(NavigationNode, args)
