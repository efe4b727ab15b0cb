"""Start and stop a node graph as separate processes, each with its own log (no ROS)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from oval_ros.mission.graphs import NodeSpec


def ros_environment(domain_id: int, log_dir: Path) -> dict[str, str]:
    """The environment every process of a mission runs with: localhost-only discovery, a
    private domain, a writable log folder and the Fast DDS profile for big images."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(log_dir)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    # The localhost profile even where the shell chose the subnet one: the mission's graph
    # is on this machine (shared memory for the images, UDP on the loopback only).
    profile = Path(sys.prefix) / "share" / "oval_ros" / "config" / "dds" / "fastdds_localhost.xml"
    if profile.is_file():
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env


def executable(name: str) -> str:
    """Where ``ros2 run oval_ros <name>`` looks, else the console script on PATH."""
    path = Path(sys.prefix) / "lib" / "oval_ros" / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"executable {name!r} not found; run ./scripts/setup.sh")
    return found


def config_dir() -> Path:
    """The installed package's ``config/`` folder (``share/oval_ros/config``)."""
    return Path(sys.prefix) / "share" / "oval_ros" / "config"


@dataclass
class NodeGraph:
    """The processes of ``nodes`` (see :mod:`oval_ros.mission.graphs`)."""

    env: dict[str, str]
    log_dir: Path
    nodes: list[NodeSpec]
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    # Words before each node's command, e.g. ``ip netns exec <ns>`` (it execs the node, so
    # the PID and the signals stay the node's own).
    prefix: list[str] = field(default_factory=list)

    def start(self) -> None:
        """Start every node with its files, parameters and remaps; stdout/stderr go to
        <log_dir>/<node>.log."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.nodes:
            self._spawn(spec, "wb")

    def restart(self, name: str) -> None:
        """Start node ``name`` again once its process has exited (a node killed mid-run),
        appending to its log; the other processes are left alone."""
        if self.procs[name].poll() is None:
            raise RuntimeError(f"{name} is still running")
        self._spawn(next(s for s in self.nodes if s.name == name), "ab")

    def _spawn(self, spec: NodeSpec, log_mode: str) -> None:
        cmd = [*self.prefix, executable(spec.executable), *spec.ros_args(config_dir())]
        log = (self.log_dir / f"{spec.name}.log").open(log_mode)
        self.procs[spec.name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                 env=self.env, start_new_session=True)

    def dead(self) -> list[str]:
        """Nodes that have exited."""
        return [n for n, p in self.procs.items() if p.poll() is not None]

    def stop(self, timeout: float = 10.0) -> dict[str, int]:
        """SIGINT every node (their clean shutdown path), SIGKILL what outlives timeout."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        codes: dict[str, int] = {}
        for name, proc in self.procs.items():
            try:
                codes[name] = proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[name] = proc.wait()
        return codes
