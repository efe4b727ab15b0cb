"""The shipped Fast DDS profiles (no ROS): well-formed, and the subnet one is the localhost
one with UDP on every interface, so that the two cannot drift apart."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DDS = ROOT / "config" / "dds"
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def _profile(name: str) -> ET.Element:
    return ET.parse(DDS / name).getroot()


def _udp(root: ET.Element) -> ET.Element:
    found = [d for d in root.iterfind(".//f:transport_descriptor", NS)
             if d.findtext("f:type", namespaces=NS) == "UDPv4"]
    assert len(found) == 1
    return found[0]


def test_localhost_profile_keeps_udp_on_the_loopback_and_shares_memory() -> None:
    root = _profile("fastdds_localhost.xml")
    whitelist = [a.text for a in _udp(root).iterfind("f:interfaceWhiteList/f:address", NS)]
    assert whitelist == ["127.0.0.1"]
    shm = [d for d in root.iterfind(".//f:transport_descriptor", NS)
           if d.findtext("f:type", namespaces=NS) == "SHM"]
    assert len(shm) == 1
    # One frame of three 640x480 images (~3.4 MB) must fit with room for the next.
    assert int(shm[0].findtext("f:segment_size", namespaces=NS) or 0) >= 8 * 2**20
    participant = root.find(".//f:participant", NS)
    assert participant is not None
    assert participant.findtext(".//f:useBuiltinTransports", namespaces=NS) == "false"
    used = [t.text for t in participant.iterfind(".//f:userTransports/f:transport_id", NS)]
    declared = [d.findtext("f:transport_id", namespaces=NS)
                for d in root.iterfind(".//f:transport_descriptor", NS)]
    assert sorted(used) == sorted(declared)


def test_subnet_profile_is_the_localhost_one_without_the_whitelist() -> None:
    local, subnet = _profile("fastdds_localhost.xml"), _profile("fastdds_subnet.xml")
    assert _udp(subnet).find("f:interfaceWhiteList", NS) is None
    for root in (local, subnet):
        udp = _udp(root)
        white = udp.find("f:interfaceWhiteList", NS)
        if white is not None:
            udp.remove(white)
        for element in root.iter():
            element.text = (element.text or "").strip()  # layout is not content
            element.tail = ""
            if element.tag.endswith("transport_id") and "udp" in element.text:
                element.text = "udp"  # transport ids may be named for what they do
    assert ET.tostring(local) == ET.tostring(subnet)
