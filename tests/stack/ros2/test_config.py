"""DdsConfig: the domain id from ROS_DOMAIN_ID, validation, the Cyclone XML it writes, and the robot file's
``dds:`` section."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
import yaml
from pydantic import ValidationError

from stack.core.robot_file import RobotFileError, load_robot_file
from stack.ros2.config import DdsConfig, cyclone_xml, loopback_config

NS = {"c": "https://cdds.io/config"}


def test_domain_id_comes_from_ros_domain_id(monkeypatch):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    assert DdsConfig().domain_id == 0
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert DdsConfig().domain_id == 42
    assert DdsConfig(domain_id=7).domain_id == 7
    for bad in ("abc", "300", "-1"):
        monkeypatch.setenv("ROS_DOMAIN_ID", bad)
        with pytest.raises(ValueError, match="ROS_DOMAIN_ID"):
            DdsConfig()


def test_bad_values_are_refused_naming_the_field():
    with pytest.raises(ValidationError, match="domain_id"):
        DdsConfig(domain_id=233)
    with pytest.raises(ValidationError, match="peers"):
        DdsConfig(peers=("10.0.0.2", "<evil/>"))
    with pytest.raises(ValidationError, match="socket_receive_buffer_bytes"):
        DdsConfig(socket_receive_buffer_bytes=1000)
    with pytest.raises(ValidationError, match="extra"):
        DdsConfig(multicats=False)


def _parse(cfg: DdsConfig) -> ET.Element:
    return ET.fromstring(cyclone_xml(cfg)).find("c:Domain", NS)


def test_loopback_xml():
    dom = _parse(loopback_config(9))
    iface = dom.find("c:General/c:Interfaces/c:NetworkInterface", NS)
    assert iface.attrib == {"name": "lo", "multicast": "false"}
    assert dom.findtext("c:General/c:AllowMulticast", namespaces=NS) == "false"
    assert [p.get("address") for p in dom.findall("c:Discovery/c:Peers/c:Peer", NS)] == ["127.0.0.1"]
    assert dom.findtext("c:Discovery/c:ParticipantIndex", namespaces=NS) == "auto"
    assert dom.find("c:Internal/c:SocketReceiveBufferSize", NS).get("max") == f"{4 * 1024 * 1024}B"
    assert dom.find("c:Tracing", NS) is None


def test_robot_network_xml():
    cfg = DdsConfig(
        domain_id=3, interface="192.168.1.10", peers=("192.168.1.20", "robot.local"), multicast=True,
        socket_receive_buffer_bytes=8 << 20, trace_file="/tmp/a&b.log",
    )  # fmt: skip
    dom = _parse(cfg)
    assert dom.find("c:General/c:Interfaces/c:NetworkInterface", NS).attrib == {
        "address": "192.168.1.10",
        "multicast": "true",
    }
    assert dom.findtext("c:General/c:AllowMulticast", namespaces=NS) == "default"
    peers = [p.get("address") for p in dom.findall("c:Discovery/c:Peers/c:Peer", NS)]
    assert peers == ["192.168.1.20", "robot.local"]
    assert dom.findtext("c:Tracing/c:OutputFile", namespaces=NS) == "/tmp/a&b.log"
    auto = _parse(DdsConfig(domain_id=3))
    assert auto.find("c:General/c:Interfaces", NS) is None and auto.find("c:Discovery/c:Peers", NS) is None


def test_robot_file_dds_section(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    base = {"name": "ugv"}
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(base))
    assert load_robot_file(path).dds == DdsConfig()
    dds = {"domain_id": 12, "interface": "wlan0", "multicast": False}
    path.write_text(yaml.safe_dump({**base, "dds": dds}))
    dds = load_robot_file(path).dds
    assert (dds.domain_id, dds.interface, dds.multicast) == (12, "wlan0", False)
    path.write_text(yaml.safe_dump({**base, "dds": {"domain": 12}}))
    with pytest.raises(RobotFileError, match=r"dds\.domain"):
        load_robot_file(path)


def test_a_missing_interface_is_named():
    from stack.ros2.node import Ros2Node

    with pytest.raises(ValueError, match=r"dds.interface 'nonexist0': no such network interface here \(.*lo"):
        Ros2Node(DdsConfig(domain_id=5, interface="nonexist0", multicast=False, peers=("127.0.0.1",)))
