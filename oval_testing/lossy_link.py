"""A lossy, delayed IP link between two network namespaces (issue 27, "Lossy links").

This kernel has no ``netem`` qdisc and no iptables/nft, so the link is made by hand: two
namespaces ``oval_a<id>`` / ``oval_b<id>`` (a per-run suffix, so parallel runs cannot
clash), each holding one end of a point-to-point TUN pair (10.77.0.1/30 in A, 10.77.0.2/30
in B, a route between them only, nothing routed off the machine). A relay process in the
root namespace reads each IP packet from one TUN device, drops it with probability
``loss`` (seeded), and writes it to the other device ``delay_s`` later (a heap of release
times); both directions alike. Its counters live in a small shared file, readable at any
time with :meth:`LossyLink.counters`.

DDS across the link (what works with the pip-installed Jazzy, Fast DDS 2.14): the UDP-only
profile of :meth:`LossyLink.write_profile` -- no shared-memory transport, which would let
the two namespaces talk through /dev/shm and bypass the link; UDP bound to the namespace's
TUN address; at most ``MAX_DATAGRAM`` bytes per datagram so that one IP packet is one DDS
fragment (a lost packet loses one fragment, which a reliable writer resends alone);
discovery by unicast initial peers (both sides' addresses, the ports of participant ids
0..``PEER_IDS``-1 of the domain), which needs no multicast on the TUN pair.
``ROS_STATIC_PEERS`` (read by rcl, honoured by rmw_fastrtps) works as well: with the
profile's initial peers removed and ``ROS_STATIC_PEERS`` set to the other side's address,
6 publishers in A and 6 subscribers in B all met (each subscriber heard all 6); the profile
is kept because it states the peers, ports included, in one file per side.

Used by ``test/test_lossy_link.py`` and ``benchmarks/lossy_link.py``; ``python -m
oval_testing.lossy_link relay ...`` is the relay process (started by :class:`LossyLink`).
"""

from __future__ import annotations

import argparse
import fcntl
import heapq
import json
import mmap
import os
import selectors
import shutil
import signal
import struct
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np

ADDRESS_A, ADDRESS_B, PREFIX = "10.77.0.1", "10.77.0.2", 30
MTU = 1500
# UDP payload per datagram: IP (20) + UDP (8) headers fit in the MTU, no IP fragmentation.
MAX_DATAGRAM = MTU - 28
PEER_IDS = 24  # participant ids per side reachable by discovery (nodes, client, tools)
# Packets a TUN device queues for the relay: a step's images are a burst of ~2 300 packets,
# and the default 500 dropped ~2 000 of them a mission (loss the relay never saw).
TX_QUEUE = 20000
_TUNSETIFF, _IFF_TUN, _IFF_NO_PI = 0x400454CA, 0x0001, 0x1000
# Counter slots: [direction][relayed, dropped, bytes]; direction 0 is A -> B.
_COUNTERS = (2, 3)


def unavailable() -> str:
    """Why a lossy link cannot be made here ('' when it can)."""
    if os.geteuid() != 0:
        return "network namespaces and TUN devices need root"
    if not os.access("/dev/net/tun", os.R_OK | os.W_OK):
        return "/dev/net/tun is missing or not accessible"
    if shutil.which("ip") is None:
        return "iproute2's `ip` is not installed"
    probe = f"oval_probe{uuid.uuid4().hex[:6]}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return ""


@dataclass(frozen=True)
class LinkCounters:
    """Packets and bytes the relay handled, per direction."""

    relayed_ab: int
    dropped_ab: int
    bytes_ab: int
    relayed_ba: int
    dropped_ba: int
    bytes_ba: int
    queue_dropped_a: int = 0  # packets A's TUN device dropped before the relay read them
    queue_dropped_b: int = 0

    @property
    def drop_fraction(self) -> float:
        """Dropped over handled packets, both directions."""
        dropped = self.dropped_ab + self.dropped_ba
        return dropped / max(dropped + self.relayed_ab + self.relayed_ba, 1)


def _open_tun(name: str) -> int:
    fd = os.open("/dev/net/tun", os.O_RDWR)
    try:
        fcntl.ioctl(fd, _TUNSETIFF, struct.pack("16sH", name.encode(), _IFF_TUN | _IFF_NO_PI))
    except OSError:
        os.close(fd)
        raise
    return fd


def _tx_dropped(ns: str, dev: str) -> int:
    done = subprocess.run(["ip", "-n", ns, "-j", "-s", "link", "show", "dev", dev],
                          capture_output=True, text=True, check=True)
    return int(json.loads(done.stdout)[0]["stats64"]["tx"]["dropped"])


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {done.stderr.strip()}")


class LossyLink:
    """Context manager: the namespaces, their TUN ends and the relay; everything is torn
    down on exit, also when setting up or the body failed.

    Args:
        work: a folder for the relay's counters, log and the DDS profiles.
        loss: probability that a packet is dropped (each direction, independently).
        delay_s: one-way delay of every packet that is not dropped.
        seed: the relay's random generator seed.
    """

    def __init__(self, work: Path, loss: float, delay_s: float, seed: int = 0) -> None:
        if not 0.0 <= loss < 1.0 or not 0.0 <= delay_s <= 5.0:
            raise ValueError(f"loss must be in [0, 1) and delay in [0, 5] s: {loss}, {delay_s}")
        self.work, self.loss, self.delay_s, self.seed = work, loss, delay_s, seed
        tag = uuid.uuid4().hex[:6]
        self.ns_a, self.ns_b = f"oval_a{tag}", f"oval_b{tag}"
        self._devs = (f"ovta{tag}", f"ovtb{tag}")
        self._namespaces: list[str] = []
        self._relay: subprocess.Popen[bytes] | None = None
        self._counter_file = work / "link_counters.bin"

    def __enter__(self) -> LossyLink:
        try:
            self._set_up()
        except BaseException:
            self._tear_down()
            raise
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._tear_down()

    def _set_up(self) -> None:
        self.work.mkdir(parents=True, exist_ok=True)
        self._counter_file.write_bytes(bytes(8 * int(np.prod(_COUNTERS))))
        fds = [_open_tun(dev) for dev in self._devs]
        try:
            # The relay inherits both ends; the devices live as long as it holds them.
            self._relay = subprocess.Popen(
                [sys.executable, "-m", "oval_testing.lossy_link", "relay",
                 "--fds", str(fds[0]), str(fds[1]), "--loss", str(self.loss),
                 "--delay", str(self.delay_s), "--seed", str(self.seed),
                 "--counters", str(self._counter_file)],
                pass_fds=fds, cwd=Path(__file__).resolve().parents[1],
                stdout=(self.work / "relay.log").open("wb"), stderr=subprocess.STDOUT,
                start_new_session=True)
        finally:
            for fd in fds:
                os.close(fd)
        for ns, dev, own, peer in ((self.ns_a, self._devs[0], ADDRESS_A, ADDRESS_B),
                                   (self.ns_b, self._devs[1], ADDRESS_B, ADDRESS_A)):
            _ip("netns", "add", ns)
            self._namespaces.append(ns)
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "mtu", str(MTU), "txqueuelen", str(TX_QUEUE))
            # Point-to-point: the peer's address only, no default route.
            _ip("-n", ns, "addr", "add", f"{own}/{PREFIX}", "peer", f"{peer}/{PREFIX}",
                "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
        if self._relay.poll() is not None:
            raise RuntimeError(f"the relay exited: {(self.work / 'relay.log').read_text()}")

    def _tear_down(self) -> None:
        if self._relay is not None and self._relay.poll() is None:
            self._relay.terminate()
            try:
                self._relay.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._relay.kill()
                self._relay.wait()
        # Deleting a namespace deletes its TUN end; processes still inside keep it alive
        # until they exit (the callers stop their graphs first).
        for ns in self._namespaces:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        self._namespaces.clear()

    def prefix(self, side: str) -> list[str]:
        """The command prefix that runs a process in namespace ``side`` ('a' or 'b')."""
        return ["ip", "netns", "exec", self.ns_a if side == "a" else self.ns_b]

    def counters(self) -> LinkCounters:
        """The relay's counters now, with the TUN devices' queue drops (while the link
        is up)."""
        values = np.fromfile(self._counter_file, dtype=np.uint64).reshape(_COUNTERS)
        queued = [_tx_dropped(self.ns_a, self._devs[0]), _tx_dropped(self.ns_b, self._devs[1])]
        return LinkCounters(*(int(v) for v in values[0]), *(int(v) for v in values[1]),
                            *queued)

    def relay_running(self) -> bool:
        """Whether the relay process is alive."""
        return self._relay is not None and self._relay.poll() is None

    def write_profile(self, side: str, domain_id: int) -> Path:
        """The Fast DDS profile for processes in namespace ``side`` (see the module
        docstring); returns its path."""
        own = ADDRESS_A if side == "a" else ADDRESS_B
        path = self.work / f"fastdds_{side}.xml"
        path.write_text(profile_xml(own, (ADDRESS_A, ADDRESS_B), domain_id))
        return path

    def environment(self, base: dict[str, str], side: str, domain_id: int) -> dict[str, str]:
        """``base`` (e.g. :func:`oval_ros.mission.graph.ros_environment`) for namespace
        ``side``: subnet discovery on ``domain_id`` with this link's profile in place of
        the loopback one."""
        env = dict(base)
        profile = str(self.write_profile(side, domain_id))
        env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                   FASTRTPS_DEFAULT_PROFILES_FILE=profile, FASTDDS_DEFAULT_PROFILES_FILE=profile)
        env.pop("ROS_STATIC_PEERS", None)  # the profile names the peers (ports included)
        return env


def profile_xml(own: str, peers: tuple[str, ...], domain_id: int) -> str:
    """A UDP-only Fast DDS profile bound to ``own`` with unicast discovery of ``peers``."""
    # RTPS well-known ports: metatraffic unicast of participant i is PB + DG*d + 10 + 2i.
    base = 7400 + 250 * domain_id + 10
    locators = "".join(
        f"<locator><udpv4><address>{address}</address><port>{base + 2 * i}</port></udpv4>"
        f"</locator>" for address in peers for i in range(PEER_IDS))
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- Written by oval_testing/lossy_link.py for one run: UDP only (no shared memory: the
     namespaces share /dev/shm), on {own}, datagrams of at most {MAX_DATAGRAM} bytes, unicast
     discovery. Heartbeats and publish mode as config/dds/fastdds_localhost.xml. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>oval_udp_link</transport_id>
        <type>UDPv4</type>
        <maxMessageSize>{MAX_DATAGRAM}</maxMessageSize>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList><address>{own}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="oval_link_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <initialPeersList>{locators}</initialPeersList>
        </builtin>
        <userTransports><transport_id>oval_udp_link</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
    <data_writer profile_name="oval_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <qos><publishMode><kind>ASYNCHRONOUS</kind></publishMode></qos>
    </data_writer>
  </profiles>
</dds>
"""


def relay(fd_a: int, fd_b: int, loss: float, delay_s: float, seed: int,
          counters: Path) -> None:
    """Move packets between the two TUN fds until SIGTERM: a seeded drop, then a fixed
    delay (packets leave in arrival order per direction)."""
    rng = np.random.default_rng(seed)
    stop = False

    def on_term(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    with counters.open("r+b") as f:
        shared = mmap.mmap(f.fileno(), 0)
    count = np.frombuffer(shared, dtype=np.uint64).reshape(_COUNTERS)
    out = {fd_a: fd_b, fd_b: fd_a}
    direction = {fd_a: 0, fd_b: 1}
    for fd in out:
        os.set_blocking(fd, False)
    sel = selectors.DefaultSelector()
    for fd in out:
        sel.register(fd, selectors.EVENT_READ)
    queue: list[tuple[float, int, int, bytes]] = []  # (release time, seq, out fd, packet)
    seq = 0
    parent = os.getppid()
    # An owner killed without its teardown must not leave the devices behind: the relay
    # holds them, so it ends when its parent is gone.
    while not stop and os.getppid() == parent:
        timeout = max(queue[0][0] - time.monotonic(), 0.0) if queue else 0.5
        try:
            ready = sel.select(timeout)
        except InterruptedError:
            continue
        now = time.monotonic()
        for key, _ in ready:
            fd = int(key.fd)
            while True:
                try:
                    packet = os.read(fd, 65535)
                except BlockingIOError:
                    break
                d = direction[fd]
                if rng.random() < loss:
                    count[d, 1] += 1
                    continue
                count[d, 0] += 1
                count[d, 2] += len(packet)
                heapq.heappush(queue, (now + delay_s, seq, out[fd], packet))
                seq += 1
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, fd, packet = heapq.heappop(queue)
            try:
                os.write(fd, packet)
            except OSError:  # the far end is down (namespace being deleted): lost
                pass


def main(argv: list[str] | None = None) -> int:
    """``relay``: the relay process (see :func:`relay`)."""
    p = argparse.ArgumentParser(prog="python -m oval_testing.lossy_link")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("relay", help="relay packets between two inherited TUN fds")
    r.add_argument("--fds", type=int, nargs=2, required=True)
    r.add_argument("--loss", type=float, required=True)
    r.add_argument("--delay", type=float, required=True)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--counters", type=Path, required=True)
    args = p.parse_args(argv)
    relay(args.fds[0], args.fds[1], args.loss, args.delay, args.seed, args.counters)
    return 0


if __name__ == "__main__":
    sys.exit(main())
