"""Every node's parameters mean what they say (oval_ros.node_kit.runtime_params).

For each node executable, started with its shipped config: every parameter is read-only
with the reason in its description (and a set is refused), or writable with when it
applies in its description, a valid new value is accepted and reads back, and a value out
of its range (or of the wrong kind) is refused with a reason and changes nothing. Then a
few runtime parameters whose change shows in behaviour: the mapping node's obstacle band
(what the next frame marks), the memory's label limit (what memory/query refuses), the
detector's vocabulary and min_period (what the next requests carry, and how often).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import ROOT, Probe, Processes, executable
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from oval_interfaces.srv import QueryMemory
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
from test_detector_node import ContractServer, frame
from test_mapping_node import publish_frame, wall_depth

from oval_ros import qos
from oval_ros.node_kit.runtime_params import READ_ONLY, ROS_OWN, RUNTIME

# Executable -> extra arguments after its shipped parameters file.
NODES: dict[str, list[str]] = {
    "mapping": [], "memory": [], "navigation": [], "base_controller": [], "detector": [],
    "camera_pose": [], "sim_bridge": [], "auto_labeller": [],
    # Not the shipped port: a rehearsal benchmark may hold it.
    "sim_detection_server": ["-p", "port:=0"],
}
# rclpy's own read-only parameter (not ours to describe).
RCLPY_READ_ONLY = {"start_type_description_service"}
# Valid new values and refused values of writable parameters no range describes.
VALID: dict[str, Any] = {
    "association": "paper", "frontier_choice": "softmax", "frontier_policy": "score",
    "image_format": "jpeg", "box_format": "normalized_1000", "vocabulary": ["cup", "chair"],
}
BAD: dict[str, Any] = {
    "association": "bogus", "frontier_choice": "bogus", "frontier_policy": "bogus",
    "image_format": "gif", "box_format": "bogus", "vocabulary": ["cup", "x" * 500],
}
# Parameters a user tunes live: they must stay runtime.
MUST_BE_RUNTIME = {
    "mapping": {"min_depth", "max_depth", "obstacle_min_height", "obstacle_max_height",
                "frontier_dbscan_eps", "frontier_dbscan_min_samples"},
    "memory": {"tau_l", "tau_u", "tau_m", "lambda_h", "association", "max_label_length"},
    "navigation": {"step_timeout", "a_s", "frontier_choice", "max_goal_length"},
    "base_controller": {"heading_gain", "approach_gain", "position_tolerance",
                        "yaw_tolerance", "safety_distance"},
    "detector": {"timeout", "min_period", "vocabulary"},
    "camera_pose": {"max_extrapolation", "max_odom_gap"},
}


def set_params(probe: Probe, client: Any, values: dict[str, Any]) -> dict[str, Any]:
    """Set each parameter on its own (non-atomic request): name -> SetParametersResult."""
    request = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
    results = probe.call(client, request).results
    return dict(zip(values, results, strict=True))


def get_params(probe: Probe, client: Any, names: list[str]) -> dict[str, Any]:
    values = probe.call(client, GetParameters.Request(names=names)).values
    return {n: parameter_value_to_python(v) for n, v in zip(names, values, strict=True)}


def bounds(d: ParameterDescriptor) -> tuple[float, float] | None:
    ranges = d.integer_range or d.floating_point_range
    return (ranges[0].from_value, ranges[0].to_value) if ranges else None


def changed(name: str, value: Any, d: ParameterDescriptor) -> Any:
    """A valid value other than ``value``: a small step inside the range."""
    if name in VALID:
        return VALID[name]
    if isinstance(value, bool):
        return not value
    span = bounds(d)
    if span is None:
        pytest.fail(f"writable {name!r} ({value!r}) has no range and no valid value here")
    low, high = span
    step = (high - low) * 0.01
    if d.type == ParameterType.PARAMETER_INTEGER:
        step = max(1, round(step))
        return int(value + step if value + step <= high else value - step)
    return float(value + step if value + step <= high else value - step)


def refused(name: str, value: Any, d: ParameterDescriptor) -> Any:
    """A value that must be refused: beyond the range, of the wrong type, or unknown."""
    if name in BAD:
        return BAD[name]
    span = bounds(d)
    if span is not None:
        low, high = span
        beyond = high + max(1.0, high - low)
        return int(beyond) if d.type == ParameterType.PARAMETER_INTEGER else float(beyond)
    if isinstance(value, bool):
        return "yes"
    pytest.fail(f"writable {name!r} ({value!r}) has no value here that it must refuse")


def same(a: Any, b: Any) -> bool:
    """Equal, floats to rounding (the wire carries doubles)."""
    if isinstance(a, float) or isinstance(b, float):
        return bool(a == pytest.approx(b))
    return bool(a == b)


def other_kind(value: Any) -> Any:
    """A different value of the same type, for a read-only parameter."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int | float):
        return value + 1
    if isinstance(value, str):
        return value + "_changed"
    return [*value, *value[:1]] if value else [""]


@pytest.mark.parametrize("name", sorted(NODES))
def test_every_parameter_applies_at_runtime_or_is_read_only_with_a_reason(
    name: str, processes: Processes, probe: Probe
) -> None:
    config = ROOT / "config" / f"{name}.yaml"
    processes.start([executable(name), "--ros-args", "--params-file", str(config),
                     *NODES[name]], name)
    node = probe.node
    lister = node.create_client(ListParameters, f"/{name}/list_parameters")
    names = [n for n in probe.call(lister, ListParameters.Request()).result.names
             if n not in ROS_OWN | RCLPY_READ_ONLY]
    describer = node.create_client(DescribeParameters, f"/{name}/describe_parameters")
    descriptors = dict(zip(names, probe.call(describer, DescribeParameters.Request(
        names=names)).descriptors, strict=True))
    setter = node.create_client(SetParameters, f"/{name}/set_parameters")
    getter = node.create_client(GetParameters, f"/{name}/get_parameters")
    start = get_params(probe, getter, names)

    read_only = sorted(n for n, d in descriptors.items() if d.read_only)
    writable = sorted(set(names) - set(read_only))
    for n in read_only:
        reason = descriptors[n].description.partition(READ_ONLY)[2]
        assert len(reason.split()) >= 3, f"{n}: read-only without a reason"
    for n in writable:
        assert RUNTIME in descriptors[n].description, f"{n}: writable, but not when it applies"
    assert MUST_BE_RUNTIME.get(name, set()) <= set(writable), processes.log_text(name)

    results = set_params(probe, setter, {n: other_kind(start[n]) for n in read_only})
    for n, result in results.items():
        assert not result.successful and "read-only" in result.reason, (n, result.reason)

    valid = {n: changed(n, start[n], descriptors[n]) for n in writable}
    for n, result in set_params(probe, setter, valid).items():
        assert result.successful, (n, valid[n], result.reason)
    now = get_params(probe, getter, names)
    assert all(same(now[n], valid[n]) for n in writable), (now, valid)
    assert all(same(now[n], start[n]) for n in read_only)

    bad = {n: refused(n, start[n], descriptors[n]) for n in writable}
    for n, result in set_params(probe, setter, bad).items():
        assert not result.successful and result.reason, (n, bad[n])
    after = get_params(probe, getter, writable)
    assert all(same(after[n], valid[n]) for n in writable), "a refusal changed something"
    assert "refused" in processes.log_text(name) or not set(BAD) & set(writable)


def occupied(grid: OccupancyGrid) -> int:
    return int((np.asarray(grid.data, dtype=np.int8) == 100).sum())


def test_mapping_obstacle_band_applies_from_the_next_frame(
    processes: Processes, probe: Probe
) -> None:
    processes.start([executable("mapping"), "--ros-args", "-p", "reliable_sensors:=true"],
                    "mapping")
    node = probe.node
    pubs = {
        "depth": node.create_publisher(Image, "camera/depth/image_raw", qos.SENSOR_PUB),
        "info": node.create_publisher(CameraInfo, "camera/camera_info", qos.SENSOR_PUB),
        "pose": node.create_publisher(PoseStamped, "camera/pose", qos.SENSOR_PUB),
    }
    maps: list[OccupancyGrid] = []
    node.create_subscription(OccupancyGrid, "map", maps.append, qos.LATCHED)
    assert probe.wait(lambda: all(p.get_subscription_count() for p in pubs.values()), 30)
    setter = node.create_client(SetParameters, "/mapping/set_parameters")
    # The wall 1 m ahead is seen up to 1.5 m above the floor: a band above that marks
    # nothing.
    high = set_params(probe, setter, {"obstacle_max_height": 5.0, "obstacle_min_height": 1.9})
    assert all(r.successful for r in high.values()), [r.reason for r in high.values()]
    t = [1.0]

    def map_after(stamp: float) -> bool:
        if not any(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 >= stamp for m in maps):
            publish_frame(pubs, t[0], wall_depth(1.0))
            t[0] += 0.25
            return False
        return True

    assert probe.wait(lambda: map_after(1.0), 30), processes.log_text("mapping")
    assert occupied(maps[-1]) == 0
    low = set_params(probe, setter, {"obstacle_min_height": 0.1, "obstacle_max_height": 1.5})
    assert all(r.successful for r in low.values())
    nxt = t[0]  # the first stamp sent from now on
    assert probe.wait(lambda: map_after(nxt), 30)
    assert occupied(maps[-1]) > 20
    # An empty band is refused as a whole: the map keeps the last valid one.
    empty = set_params(probe, setter, {"obstacle_min_height": 1.6})["obstacle_min_height"]
    assert not empty.successful and "obstacle_max_height" in empty.reason
    clear = node.create_client(Trigger, "map/clear")
    assert probe.call(clear, Trigger.Request()).success
    maps.clear()
    nxt = t[0]
    assert probe.wait(lambda: map_after(nxt), 30)
    assert occupied(maps[-1]) > 20


def test_memory_label_limit_applies_to_the_next_query(
    processes: Processes, probe: Probe, tmp_path: Any
) -> None:
    processes.start([executable("memory"), "--ros-args", "-p",
                     f"db_path:={tmp_path / 'memory.sqlite'}", "-p", "use_embedding:=false",
                     "-p", "use_wordnet:=false"], "memory")
    node = probe.node
    query = node.create_client(QueryMemory, "memory/query")
    setter = node.create_client(SetParameters, "/memory/set_parameters")
    assert probe.call(query, QueryMemory.Request(goal="armchair")).success, \
        processes.log_text("memory")
    assert set_params(probe, setter, {"max_label_length": 4})["max_label_length"].successful
    answer = probe.call(query, QueryMemory.Request(goal="armchair"))
    assert not answer.success and "longer than 4" in answer.message
    bad = set_params(probe, setter, {"tau_l": 0.9})["tau_l"]  # above tau_u (0.8)
    assert not bad.successful and "tau_u" in bad.reason
    assert set_params(probe, setter, {"max_label_length": 64})["max_label_length"].successful
    assert probe.call(query, QueryMemory.Request(goal="armchair")).success


@pytest.fixture
def contract_server() -> Iterator[ContractServer]:
    srv = ContractServer()
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def test_detector_vocabulary_and_min_period_apply_to_the_next_requests(
    processes: Processes, probe: Probe, contract_server: ContractServer, tmp_path: Any
) -> None:
    params = tmp_path / "detector.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {
        "url": f"http://127.0.0.1:{contract_server.server_port}/detect", "timeout": 0.5,
        "vocabulary": ["mug"], "reliable_sensors": True}}}))
    processes.start([executable("detector"), "--ros-args", "--params-file", str(params)],
                    "detector")
    node = probe.node
    images = node.create_publisher(Image, "camera/color/image_raw", qos.SENSOR_PUB)
    setter = node.create_client(SetParameters, "/detector/set_parameters")
    served = contract_server.served
    sent = [0]

    def requests() -> list[dict[str, Any]]:
        with served.lock:
            return list(served.requests)

    def feed_until(predicate: Any) -> bool:
        images.publish(frame(sent[0], 1.0 + 0.1 * sent[0]))
        sent[0] += 1
        return bool(predicate())

    assert probe.wait(lambda: images.get_subscription_count() > 0, 30)
    # Past the server's scripted failures (500, hang, garbage) to plain answers.
    assert probe.wait(lambda: feed_until(lambda: len(requests()) >= 5), 30), \
        processes.log_text("detector")
    assert "mug" in requests()[-1]["prompts"]
    assert set_params(probe, setter, {"vocabulary": ["teapot"]})["vocabulary"].successful
    assert probe.wait(lambda: feed_until(
        lambda: "teapot" in requests()[-1]["prompts"]), 20)
    assert "mug" not in requests()[-1]["prompts"]

    assert set_params(probe, setter, {"min_period": 60.0})["min_period"].successful
    settled = len(requests()) + 1  # one may have started before the change
    assert not probe.wait(lambda: feed_until(lambda: len(requests()) > settled), 3.0)
    assert set_params(probe, setter, {"min_period": 0.0})["min_period"].successful
    assert probe.wait(lambda: feed_until(lambda: len(requests()) > settled + 1), 20), \
        "the rate limit lifted at runtime lets requests start again"
