"""A fake DDS binding for the ROS 2 source and outputs: a node that records subscriptions and publishers and
delivers messages on demand, rosbags' ROS 2 Humble classes as the message types, QoS profiles as names."""

from __future__ import annotations

import time
from types import SimpleNamespace
from typing import Any

from stack.ros2.binding import Ros2Binding
from tests.stack.replay.bags import TS2

QOS = SimpleNamespace(SENSOR="SENSOR", LATCHED="LATCHED", RELIABLE="RELIABLE", COMMAND="COMMAND")
M = TS2.types


class FakePublisher:
    def __init__(self) -> None:
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


class FakeNode:
    """``subs`` / ``pubs``: topic -> (message class, QoS name, callback / publisher)."""

    def __init__(self) -> None:
        self.subs: dict[str, tuple[type, str, Any]] = {}
        self.pubs: dict[str, tuple[type, str, FakePublisher]] = {}
        self.mismatches: list[tuple[str, str, str]] = []
        self.closed = False

    def subscribe(self, topic: str, msg_type: type, qos: str, callback: Any) -> None:
        self.subs[topic] = (msg_type, qos, callback)

    def publisher(self, topic: str, msg_type: type, qos: str) -> FakePublisher:
        pub = FakePublisher()
        self.pubs[topic] = (msg_type, qos, pub)
        return pub

    def type_mismatches(self) -> list[tuple[str, str, str]]:
        return list(self.mismatches)

    def close(self) -> None:
        self.closed = True

    def deliver(self, topic: str, msg: Any, age_s: float = 0.0) -> None:
        """Call the topic's callback as a DDS reader would, the message received ``age_s`` ago."""
        self.subs[topic][2](msg, time.monotonic() - age_s)

    def sent(self, topic: str) -> list[Any]:
        return self.pubs[topic][2].sent


def fake_binding() -> tuple[Ros2Binding, FakeNode]:
    node = FakeNode()
    return Ros2Binding(node, M, QOS), node
