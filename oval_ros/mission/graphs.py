"""The node graphs this package starts, described once (no ROS).

``oval_mission`` starts a graph from these descriptions, and the launch files under
``launch/`` are rendered from them (:mod:`oval_ros.mission.launch_files`; a test compares
the committed files with the rendering), so the processes a user launches on a real Jazzy
and the ones the mission starts cannot drift apart.

- :func:`simulated_graph`: the stepped simulator with its privileged outputs (segmentation,
  ground-truth camera pose) and the simulated labeller: the reproducible benchmark graph.
- :func:`rehearsal_graph`: the real robot's graph in simulation. ``sim_bridge`` plays a
  velocity-driven base and publishes only what a robot's drivers publish (colour, depth,
  camera_info, odom, /clock); detections come from the ``detector`` node through HTTP from a
  stand-in model server, the camera pose from ``camera_pose`` on odometry, and the discrete
  actions are driven closed-loop by ``base_controller``.
- :func:`real_robot_graph`: the robot's nodes alone, remapped to a TurtleBot 4's drivers
  (Create 3 base, OAK-D camera) and a detection model server.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

ParameterValue = bool | int | float | str


@dataclass(frozen=True)
class NodeSpec:
    """One process of a graph: ``ros2 run oval_ros <executable> --ros-args ...``.

    Args:
        executable: the package's executable (also the node's name).
        params_files: parameter files of the package's ``config/`` folder, in order.
        parameters: overrides after the files (``-p name:=value``).
        remaps: topic and service remappings (``-r from:=to``).
    """

    executable: str
    params_files: tuple[str, ...] = ()
    parameters: Mapping[str, ParameterValue] = field(default_factory=dict)
    remaps: tuple[tuple[str, str], ...] = ()

    @property
    def name(self) -> str:
        """The node's name (every executable names its node after itself)."""
        return self.executable

    def ros_args(self, config_dir: Path) -> list[str]:
        """The arguments after the executable: ``--ros-args`` with files, values, remaps."""
        args = ["--ros-args"]
        for file in self.params_files:
            args += ["--params-file", str(config_dir / file)]
        for key, value in self.parameters.items():
            args += ["-p", f"{key}:={format_value(value)}"]
        for source, target in self.remaps:
            args += ["-r", f"{source}:={target}"]
        return args


def format_value(value: ParameterValue) -> str:
    """A parameter value as the ROS command line reads it (YAML scalars)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        # Quoted, so a value such as "1.0" or "true" stays a string.
        return "'" + value.replace("'", "''") + "'" if value else "''"
    return repr(value)


def with_parameters(spec: NodeSpec, **parameters: ParameterValue) -> NodeSpec:
    """``spec`` with more (or replaced) parameter overrides."""
    return NodeSpec(spec.executable, spec.params_files, {**spec.parameters, **parameters},
                    spec.remaps)


def _spec(executable: str, files: tuple[str, ...] = (),
          parameters: Mapping[str, ParameterValue] | None = None,
          remaps: tuple[tuple[str, str], ...] = ()) -> NodeSpec:
    """A node with its own config file first, then ``files``, then ``parameters``."""
    return NodeSpec(executable, (f"{executable}.yaml", *files), dict(parameters or {}), remaps)


# On simulator time with reliable sensor streams: runs that must be reproducible.
SIM_TIME: dict[str, ParameterValue] = {"use_sim_time": True}
REPRODUCIBLE: dict[str, ParameterValue] = {**SIM_TIME, "reliable_sensors": True}


def simulated_graph(seed: int = 0, max_steps: int = 500) -> list[NodeSpec]:
    """The stepped simulator's graph: reproducible, what ``oval_mission`` runs by default."""
    return [
        _spec("sim_bridge"),
        _spec("auto_labeller", parameters={"seed": seed, **REPRODUCIBLE}),
        _spec("mapping", parameters=REPRODUCIBLE),
        _spec("memory", parameters=REPRODUCIBLE),
        _spec("navigation", parameters={"seed": seed, "max_steps": max_steps,
                                        **REPRODUCIBLE}),
    ]


def rehearsal_graph(seed: int = 0, max_steps: int = 500,
                    detector_latency: float = 0.2) -> list[NodeSpec]:
    """The real robot's graph on the simulated base (``config/rehearsal.yaml`` for every
    node: the robot, the driver's streams, the stand-in model server, the base controller).
    Only the model server reads ground truth (``evaluation/``): it stands in for a model."""
    files = ("rehearsal.yaml",)
    return [
        _spec("sim_bridge", files),
        _spec("sim_detection_server", files, {"seed": seed, "latency": detector_latency,
                                              **REPRODUCIBLE}),
        _spec("detector", files, REPRODUCIBLE),
        _spec("camera_pose", files, REPRODUCIBLE),
        _spec("base_controller", files, SIM_TIME),
        _spec("mapping", files, REPRODUCIBLE),
        _spec("memory", files, REPRODUCIBLE),
        _spec("navigation", files, {"seed": seed, "max_steps": max_steps, **REPRODUCIBLE}),
    ]


# A TurtleBot 4's drivers (Create 3 base, OAK-D Pro with depth aligned to colour) and its
# localiser (AMCL's pose), as `ros2 topic list` shows them on a standard install.
TURTLEBOT4_TOPICS = {
    "cmd_vel": "/cmd_vel",
    "odom": "/odom",
    "camera/depth/image_raw": "/oakd/stereo/image_raw",
    "camera/camera_info": "/oakd/stereo/camera_info",
    "camera/color/image_raw": "/oakd/rgb/image_raw",
    "localisation_pose": "/amcl_pose",
}
# Who reads which of those streams.
_READS = {
    "detector": ("camera/color/image_raw",),
    "camera_pose": ("odom", "camera/camera_info", "localisation_pose"),
    "base_controller": ("cmd_vel", "odom", "camera/depth/image_raw", "camera/camera_info"),
    "mapping": ("camera/depth/image_raw", "camera/camera_info"),
    "memory": ("camera/depth/image_raw", "camera/camera_info", "camera/color/image_raw"),
    "navigation": ("camera/camera_info", "camera/color/image_raw"),
}


def real_robot_graph() -> list[NodeSpec]:
    """The robot's nodes on a TurtleBot 4 (``config/real_robot.yaml`` for every node),
    remapped to its drivers; the detector posts to a model server (set its ``url``)."""
    return [_spec(name, ("real_robot.yaml",),
                  remaps=tuple((topic, TURTLEBOT4_TOPICS[topic]) for topic in topics))
            for name, topics in _READS.items()]
