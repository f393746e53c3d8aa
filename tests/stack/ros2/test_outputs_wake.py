"""The outputs over loopback DDS: a costmap handed to the observer hook goes on the wire as soon as it
arrives, not on the command thread's next period (here the command thread is held inside a publish, so a
costmap that waited for it would never arrive); a map sooner than ``map_rate_hz`` allows waits for its
slot and goes out as the newest one."""

from __future__ import annotations

import threading
import time

import numpy as np

from stack.core import Costmap
from stack.core.robot_file import SIM_ROBOT_FILE, load_robot_file
from stack.recording.navigation import NAV2_OCCUPANCY
from stack.ros2 import COMMAND, LATCHED, Ros2Node, msgs, qos
from stack.ros2.binding import Ros2Binding
from stack.ros2.outputs import Ros2Outputs
from stack.runtime.snapshots import MapSnapshot


def _wait(cond, what, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.005)


class _HeldCommands:
    """A DDS node whose ``cmd_topic`` publisher holds every publish until ``release`` is set (a command
    thread busy in a write); every other endpoint is the node's own."""

    def __init__(self, node: Ros2Node, cmd_topic: str) -> None:
        self.node, self.cmd_topic = node, cmd_topic
        self.entered, self.release = threading.Event(), threading.Event()

    def publisher(self, topic, msg_type, qos_profile):
        pub = self.node.publisher(topic, msg_type, qos_profile)
        if topic != self.cmd_topic:
            return pub
        send = pub.publish

        def held(msg):
            self.entered.set()
            self.release.wait(20.0)
            send(msg)

        pub.publish = held
        return pub

    def subscribe(self, *args, **kwargs):
        return self.node.subscribe(*args, **kwargs)


class _Output:
    def __init__(self, cm):
        self.local_inflated = cm
        self.global_ = cm


def _map(t: float, fill: int) -> MapSnapshot:
    cm = Costmap(t, "odom", np.full((4, 5), fill, np.uint8), 0.2, (0.0, 0.0))
    return MapSnapshot(t, _Output(cm), {}, 1)


def test_a_costmap_is_on_the_wire_without_waiting_for_the_command_thread(dds_config):
    robot = load_robot_file(SIM_ROBOT_FILE)
    io = robot.ros2.model_copy(update={"cmd_rate_hz": 5.0, "map_rate_hz": 1.0, "diagnostics_rate_hz": 0.1})
    robot = robot.model_copy(update={"dds": dds_config, "ros2": io})
    node = Ros2Node(dds_config, name="outputs_under_test")
    held = _HeldCommands(node, io.cmd_vel_topic)
    out = Ros2Outputs(robot, binding=Ros2Binding(held, msgs.MESSAGE_TYPES, qos), use_sim_time=False)
    watcher = Ros2Node(dds_config, name="costmap_watcher")
    lock, wire = threading.Lock(), []

    def seen(kind):
        def on(msg, mono):
            with lock:
                wire.append((kind, msg))

        return on

    def kinds():
        with lock:
            return [k for k, _ in wire]

    grids = watcher.subscribe(io.local_costmap_topic, msgs.OccupancyGrid, LATCHED, seen("costmap"))
    twists = watcher.subscribe(io.cmd_vel_topic, msgs.Twist, COMMAND, seen("cmd_vel"))
    try:
        _wait(lambda: grids.matched() and twists.matched(), "the watcher to match the outputs")
        out.start()
        _wait(held.entered.is_set, "the command thread's first publish")
        out.on_publish("map", _map(1.0, 10), 1.0)
        _wait(lambda: "costmap" in kinds(), "the costmap while the command thread is busy")
        assert "cmd_vel" not in kinds()  # nothing went out on the command thread meanwhile

        out.on_publish("map", _map(1.1, 20), 1.1)  # both within 1 / map_rate_hz of the first
        out.on_publish("map", _map(1.2, 30), 1.2)
        _wait(lambda: kinds().count("costmap") == 2, "the newest map once its slot opened")
        held.release.set()
        _wait(lambda: "cmd_vel" in kinds(), "cmd_vel once released")
    finally:
        held.release.set()
        out.stop()
        watcher.close()
        node.close()
    with lock:
        costmaps = [m for k, m in wire if k == "costmap"]
    # the middle map was replaced by the newest before its slot opened
    first, newest = (int(NAV2_OCCUPANCY[c]) for c in (10, 30))
    assert int(NAV2_OCCUPANCY[20]) not in (first, newest)
    assert [int(np.asarray(m.data)[0]) for m in costmaps] == [first, newest]
