"""Ros2Node: ROS 2 names and QoS as discovery reports them, callbacks that fail, type mismatches, sim time,
and that a loopback configuration keeps every socket and address on 127.0.0.1."""

from __future__ import annotations

import logging
import os
import re
import threading
import time

import pytest

from stack.ros2.config import DdsConfig, cyclone_xml
from stack.ros2.msgs import Clock, Image, OccupancyGrid, Path, PointCloud2, Time, Twist, Vector3
from stack.ros2.node import Ros2Node, TypeMismatch, dds_topic, ros_type, stamp, to_seconds
from stack.ros2.qos import COMMAND, LATCHED, RELIABLE, SENSOR


def _wait(cond, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_topic_and_type_names_follow_ros2():
    assert dds_topic("/cmd_vel") == "rt/cmd_vel" == dds_topic("cmd_vel")
    assert dds_topic("/camera/image_raw") == "rt/camera/image_raw"
    for bad in ("", "/", "/a//b", "/2d", "/a b", "rt/x/"):
        with pytest.raises(ValueError, match="not a ROS 2 topic name"):
            dds_topic(bad)
    assert ros_type("sensor_msgs::msg::dds_::PointCloud2_") == "sensor_msgs/msg/PointCloud2"
    assert ros_type("SomeVendorType") == "SomeVendorType"


@pytest.mark.parametrize("t", [0.0, 1_700_000_000.123456789, -1.25, 12.999999999])
def test_stamp_round_trips(t):
    s = stamp(t)
    assert 0 <= s.nanosec < 1_000_000_000
    assert to_seconds(s) == pytest.approx(t, abs=1e-9)
    assert stamp(to_seconds(Time(sec=5, nanosec=7))) == Time(sec=5, nanosec=7)


PROFILES = {
    "SENSOR": (SENSOR, PointCloud2, ("best_effort", "volatile", "keep_last", 5)),
    "COMMAND": (COMMAND, Twist, ("reliable", "volatile", "keep_last", 1)),
    "LATCHED": (LATCHED, OccupancyGrid, ("reliable", "transient_local", "keep_last", 1)),
    "RELIABLE": (RELIABLE, Path, ("reliable", "volatile", "keep_last", 10)),
}


def test_endpoints_carry_ros2_topic_type_and_qos(dds_config):
    with Ros2Node(dds_config) as node:
        for name, (qos, msg_type, _) in PROFILES.items():
            node.publisher(f"/ros2wire_test/{name.lower()}", msg_type, qos)
            node.subscribe(f"/ros2wire_test/{name.lower()}", msg_type, qos, lambda _m, _t: None)
        eps = {(e.kind, e.topic): e for e in node.endpoints() if e.local}
        for name, (_, msg_type, expected) in PROFILES.items():
            for kind in ("pub", "sub"):
                e = eps[(kind, f"rt/ros2wire_test/{name.lower()}")]
                pkg, typ = msg_type.__module__, msg_type.__name__
                assert e.type_name == msg_type.__idl_typename__, pkg
                assert re.fullmatch(rf"[a-z0-9_]+::msg::dds_::{typ}_", e.type_name)
                assert (e.reliability, e.durability, e.history, e.depth) == expected, (name, kind)
                assert e.ros_topic == f"/ros2wire_test/{name.lower()}"


def test_latched_publisher_reaches_a_late_subscriber_and_callbacks_run(dds_config):
    with Ros2Node(dds_config) as node:
        grid = OccupancyGrid()
        grid.info.width, grid.info.height = 3, 1
        grid.data = [0, 100, -1]
        pub = node.publisher("/ros2wire_test/map", OccupancyGrid, LATCHED)
        pub.publish(grid)
        got = []
        node.subscribe("/ros2wire_test/map", OccupancyGrid, LATCHED, lambda m, rx: got.append((m, rx)))
        assert _wait(lambda: got)
        assert got[0][0].data.tolist() == [0, 100, -1] and got[0][1] <= time.monotonic()


def test_a_failing_callback_is_logged_counted_and_the_reader_goes_on(dds_config, caplog):
    with Ros2Node(dds_config) as node:
        seen: list[float] = []
        threads: set[str] = set()

        def callback(msg: Twist, _rx: float) -> None:
            threads.add(threading.current_thread().name)
            seen.append(msg.linear.x)
            if msg.linear.x == 1.0:
                raise RuntimeError("bad twist")

        sub = node.subscribe("/ros2wire_test/cmd", Twist, RELIABLE, callback)
        pub = node.publisher("/ros2wire_test/cmd", Twist, RELIABLE)
        assert _wait(lambda: pub.matched() == 1)
        with caplog.at_level(logging.ERROR, logger="stack.ros2.node"):
            for x in (1.0, 2.0, 3.0):
                pub.publish(Twist(linear=Vector3(x=x)))
            assert _wait(lambda: len(seen) == 3)
        assert seen == [1.0, 2.0, 3.0]
        assert (sub.received, sub.callback_errors) == (3, 1)
        assert "its callback raised" in caplog.text and "bad twist" in caplog.text
        assert threads == {"ros2-offroad_nav"}
        with pytest.raises(TypeError, match="publishes Twist"):
            pub.publish(Vector3())


def test_a_publisher_under_another_type_is_detected(dds_config):
    with Ros2Node(dds_config, name="us") as us, Ros2Node(dds_config, name="them") as them:
        got = []
        us.subscribe("/ros2wire_test/points", PointCloud2, SENSOR, lambda m, _t: got.append(m))
        us.subscribe("/ros2wire_test/fine", Twist, SENSOR, lambda m, _t: None)
        them.publisher("/ros2wire_test/points", Image, SENSOR).publish(Image())
        them.publisher("/ros2wire_test/fine", Twist, SENSOR)
        expected = [
            TypeMismatch("/ros2wire_test/points", "sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/Image")
        ]
        assert _wait(lambda: us.type_mismatches() == expected), us.type_mismatches()
        assert got == []
        assert them.type_mismatches() == []


def test_sim_time_follows_clock(dds_config):
    sim = dds_config.model_copy(update={"use_sim_time": True})
    with Ros2Node(sim, name="sim") as node:
        assert node.now() == 0.0
        clock = node.publisher("/clock", Clock, SENSOR)
        clock.publish(Clock(clock=stamp(42.5)))
        assert _wait(lambda: node.now() == 42.5)


def test_one_domain_one_configuration_per_process(dds_config):
    with Ros2Node(dds_config):
        other = dds_config.model_copy(update={"socket_receive_buffer_bytes": 1 << 20})
        with pytest.raises(ValueError, match="another configuration"):
            Ros2Node(other)


def _udp_sockets_of_this_process() -> list[tuple[str, int]]:
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] in inodes:
                    addr, port = cols[1].split(":")
                    out.append((addr, int(port, 16)))
    return out


def test_loopback_config_keeps_everything_on_127_0_0_1(private_dds_config: DdsConfig, tmp_path):
    """Cyclone binds its receive sockets to the wildcard address (it has no option to bind them to an
    interface) and its one transmit socket to the selected interface's address; every address it puts in
    its locators or sends discovery to is 127.0.0.1."""
    assert "<AllowMulticast>false</AllowMulticast>" in cyclone_xml(private_dds_config)
    before = set(_udp_sockets_of_this_process())
    trace = tmp_path / "cyclone.log"
    cfg = private_dds_config.model_copy(update={"trace_file": str(trace)})
    with Ros2Node(cfg) as node:
        node.publisher("/ros2wire_test/twist", Twist, COMMAND)
        sockets = set(_udp_sockets_of_this_process()) - before
        time.sleep(0.3)
    assert sockets, "no UDP socket was opened"
    assert {addr for addr, _ in sockets} <= {"0100007F", "00000000"}  # 127.0.0.1 (transmit), wildcard
    assert any(a == "0100007F" for a, _ in sockets)
    log = trace.read_text()
    assert re.search(r"selected interfaces: lo \(", log)
    assert "ownip: udp/127.0.0.1" in log
    addrs = set(re.findall(r"udp/(\d+\.\d+\.\d+\.\d+):\d+", log))
    assert addrs == {"127.0.0.1"}, addrs


def test_the_node_is_announced_to_the_ros2_graph(dds_config):
    """``ros_discovery_info`` (what ``ros2 node list`` reads) names the node and its readers and writers."""
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    from stack.ros2.msgs import ParticipantEntitiesInfo
    from stack.ros2.node import GRAPH_TOPIC
    from stack.ros2.qos import Qos

    with Ros2Node(dds_config, name="robot_nav") as node, Ros2Node(dds_config, name="watcher") as watcher:
        pub = node.publisher("/ros2wire_test/cmd_vel", Twist, COMMAND)
        sub = node.subscribe("/ros2wire_test/odom_twist", Twist, COMMAND, lambda _m, _t: None)
        p = watcher._participant  # noqa: SLF001 - a raw reader of the graph topic, as a ROS 2 tool has
        reader = DataReader(
            p,
            Topic(p, GRAPH_TOPIC, ParticipantEntitiesInfo),
            qos=Qos("reliable", "transient_local", 50).to_cyclone(),
        )
        infos: dict[bytes, ParticipantEntitiesInfo] = {}

        def announced() -> bool:
            infos.update({s.gid.data: s for s in reader.take(50)})
            return any(
                n.node_name == "robot_nav" and n.writer_gid_seq and n.reader_gid_seq
                for s in infos.values()
                for n in s.node_entities_info_seq
            )

        assert _wait(announced)
        gid = node._participant.guid.bytes + bytes(8)  # noqa: SLF001
        (entry,) = infos[gid].node_entities_info_seq
        assert (entry.node_namespace, entry.node_name) == ("/", "robot_nav")
        assert [g.data for g in entry.writer_gid_seq] == [pub._writer.guid.bytes + bytes(8)]  # noqa: SLF001
        assert [g.data for g in entry.reader_gid_seq] == [sub.reader.guid.bytes + bytes(8)]
    with pytest.raises(ValueError, match="node name"):
        Ros2Node(dds_config, name="2fast")
