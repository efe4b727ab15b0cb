"""Shared fixtures: a localhost-only ROS environment, node processes, an rclpy probe."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
# The test support package (oval_testing) is never installed: it is found at the root.
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))

# Never let DDS discovery leave the machine; keep tests off the user's default domain.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "61")
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="oval_ros_log_"))
# Nodes' default files (the memory database) go to a scratch ROS_HOME, not the user's.
os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="oval_ros_home_")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
# Shared memory for big images, fast heartbeats, UDP on the loopback only (see
# config/dds/fastdds_localhost.xml), whichever profile the shell had.
os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = \
    str(ROOT / "config" / "dds" / "fastdds_localhost.xml")


_BASE_DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
_domains = itertools.count()


@pytest.fixture(autouse=True)
def private_domain() -> Iterator[int]:
    """Each test on its own ROS domain (within 0..101): endpoints of an earlier test's
    processes, still in the discovery cache, can never be mistaken for this test's."""
    domain = _BASE_DOMAIN + next(_domains) % max(1, 102 - _BASE_DOMAIN)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    yield domain
    os.environ["ROS_DOMAIN_ID"] = str(_BASE_DOMAIN)


def wait_until(predicate: Callable[[], bool], timeout: float, step: Callable[[], None]) -> bool:
    """Call ``step`` until ``predicate`` holds or ``timeout`` seconds pass (monotonic clock)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        step()
    return predicate()


def flatten(section: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested YAML keys as ROS names them (``robot: {radius: ..}`` -> ``robot.radius``)."""
    flat: dict[str, Any] = {}
    for key, value in section.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def teardown_cut() -> str:
    """What run_node's GIL-free watchdog prints before it exits 1 (a teardown hung inside
    rmw): faulthandler's header for its timeout (imported late: conftest needs no ROS)."""
    from oval_ros.node_kit.common import TEARDOWN_GRACE_S, TEARDOWN_LIMIT_S

    return f"Timeout (0:00:{TEARDOWN_LIMIT_S + TEARDOWN_GRACE_S:02.0f})!"


def clean_exit(code: int | None, log: str) -> bool:
    """A node's exit after Ctrl-C as run_node promises it: 0, or 1 where the watchdog cut a
    DDS teardown that hung inside rmw (README, "Ctrl-C always ends a node")."""
    return code == 0 or (code == 1 and teardown_cut() in log)


class Probe:
    """An rclpy node on a private Context, spun by the test itself."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_once(self) -> None:
        """Process callbacks for up to 50 ms."""
        self.executor.spin_once(timeout_sec=0.05)

    def wait(self, predicate: Callable[[], bool], timeout: float = 60.0) -> bool:
        """Spin until ``predicate`` holds or the timeout passes."""
        return wait_until(predicate, timeout, self.spin_once)

    def call(self, client: Any, request: Any, timeout: float = 60.0,
             resend: float | None = 10.0) -> Any:
        """Call a service and wait for the response (waits for the server first).

        The request is sent again every ``resend`` seconds until one is answered: Fast DDS
        drops a response when the server has not matched the client's response reader yet,
        which happens to the first request to a server that has just started although the
        service reads as ready. ``resend=None`` for a request that must not be sent twice
        (send an idempotent one on the same client first)."""
        assert self.wait(client.service_is_ready, timeout), f"service {client.srv_name} absent"
        futures = [client.call_async(request)]

        def answered() -> bool:
            if any(f.done() for f in futures):
                return True
            if self.wait(lambda: any(f.done() for f in futures), resend or timeout):
                return True
            if resend is not None:
                futures.append(client.call_async(request))
            return False

        assert wait_until(answered, timeout, lambda: None), f"no response from {client.srv_name}"
        return next(f for f in futures if f.done()).result()

    def close(self) -> None:
        """Destroy the node and shut the private context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def probe() -> Iterator[Probe]:
    """A fresh probe node per test."""
    p = Probe(f"test_probe_{os.getpid()}")
    yield p
    p.close()


class Processes:
    """Started node processes; stopped with SIGINT (then SIGKILL) at teardown."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[tuple[subprocess.Popen[bytes], Path]] = []

    def start(self, cmd: list[str], name: str) -> subprocess.Popen[bytes]:
        """Start ``cmd`` with stdout/stderr captured into ``<log_dir>/<name>.log``."""
        log = self.log_dir / f"{name}.log"
        proc = subprocess.Popen(
            cmd, stdout=log.open("wb"), stderr=subprocess.STDOUT, env=os.environ.copy()
        )
        self.procs.append((proc, log))
        return proc

    def stop_all(self) -> dict[str, int | None]:
        """Interrupt every process, wait, and return their exit codes by log name."""
        codes: dict[str, int | None] = {}
        for proc, _ in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc, log in self.procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            codes[log.stem] = proc.returncode
        return codes

    def log_text(self, name: str) -> str:
        """Everything a process printed so far."""
        return (self.log_dir / f"{name}.log").read_text(errors="replace")


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    """Node processes started by a test, stopped after it."""
    procs = Processes(tmp_path)
    yield procs
    procs.stop_all()


def executable(name: str) -> str:
    """Path of an installed executable, where `ros2 run oval_ros <name>` would find it."""
    path = Path(sys.prefix) / "lib" / "oval_ros" / name
    if not path.exists():
        pytest.fail(f"{path} is missing: run ./scripts/setup.sh")
    return str(path)
