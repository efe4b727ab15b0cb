"""Process level (issue 27, "Lossy links"): the mission's graph split across two network
namespaces joined by a TUN relay with 1 % loss and 50 ms delay each way
(oval_testing.lossy_link, oval_testing.split_mission; benchmarks/lossy_link.py is the long
version). The drivers (simulator, labeller) are in A, mapping, memory, navigation and the
client in B. With the graph's reliable sensor streams every frame must arrive whole and the
goal complete as on a clean link; the link itself must drop and delay what it is told to.
Skips where namespaces or TUN devices cannot be made (not root, no /dev/net/tun).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from oval_testing.lossy_link import ADDRESS_B, LossyLink, unavailable
from oval_testing.split_mission import format_result, run_split

REASON = unavailable()
pytestmark = pytest.mark.skipif(bool(REASON), reason=f"no lossy link here: {REASON}")

# A UDP echo server in B; the test sends from A through the relay.
ECHO = ("import socket,sys\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM)\n"
        "s.bind((sys.argv[1],int(sys.argv[2])))\nprint('ready',flush=True)\n"
        "while True:\n d,a=s.recvfrom(2048)\n s.sendto(d,a)\n")
SEND = ("import socket,sys,time,json\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM)\n"
        "s.settimeout(0.5)\nback=[]\nfor i in range(int(sys.argv[3])):\n"
        " t=time.monotonic();s.sendto(str(i).encode(),(sys.argv[1],int(sys.argv[2])))\n"
        " try:\n  s.recvfrom(2048);back.append(time.monotonic()-t)\n"
        " except socket.timeout:\n  pass\nprint(json.dumps(back))\n")


def test_the_link_drops_and_delays_and_is_torn_down(tmp_path: Path) -> None:
    with LossyLink(tmp_path, loss=0.05, delay_s=0.05, seed=1) as link:
        namespaces = (link.ns_a, link.ns_b)
        echo = subprocess.Popen([*link.prefix("b"), sys.executable, "-c", ECHO, ADDRESS_B,
                                 "9999"], stdout=subprocess.PIPE)
        try:
            assert echo.stdout is not None and echo.stdout.readline().strip() == b"ready"
            sent = subprocess.run([*link.prefix("a"), sys.executable, "-c", SEND, ADDRESS_B,
                                   "9999", "200"], capture_output=True, check=True, timeout=120)
        finally:
            echo.kill()
            echo.wait()
        counters = link.counters()
        # Routes between the two ends only: nothing from a namespace leaves the machine.
        routes = [subprocess.run(["ip", "-n", ns, "route"], capture_output=True, text=True,
                                 check=True).stdout for ns in namespaces]
    rtts = json.loads(sent.stdout)
    # 5 % each way: about 90 % of the 200 round trips come back, each after >= 2 x 50 ms.
    assert 150 <= len(rtts) <= 199, len(rtts)
    assert min(rtts) >= 0.1, min(rtts)
    assert counters.dropped_ab >= 1 and counters.dropped_ba >= 1, counters
    assert 0.01 <= counters.drop_fraction <= 0.12, counters
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not any(ns in listed for ns in namespaces), listed
    assert all("default" not in r and r.strip() for r in routes), routes


def test_a_goal_across_a_lossy_link(tmp_path: Path) -> None:
    start = time.monotonic()
    result = run_split(tmp_path, ["cup"], loss=0.01, delay_s=0.05,
                       domain_id=int(os.environ.get("OVAL_LOSSY_DOMAIN_ID", "23")),
                       goal_timeout=240.0)
    report = f"{format_result(result)} ({time.monotonic() - start:.0f} s; logs {tmp_path})"
    assert not result.error, report
    assert [g["success"] for g in result.goals] == [True], report
    assert set(result.exit_codes.values()) == {0}, (result.exit_codes, report)
    counters = result.counters
    assert counters is not None and counters.dropped_ab > 0, report
    # The relay alone decides what is lost: the TUN queues hold a step's burst.
    assert counters.queue_dropped_a == counters.queue_dropped_b == 0, report
    # Reliable streams: every frame the simulator published reached B whole, none of the
    # mapping's or memory's frames lost a part.
    assert result.depth_frames_received >= result.steps > 0, report
    for node in ("mapping", "memory"):
        assert "unmatched_stamp" not in result.drops[node], report
