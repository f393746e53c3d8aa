"""What a ROS 2 stage or publisher needs from the DDS layer, in one small object: the node, the message
types by ROS 2 name and the QoS profiles. Tests hand in a fake (a recording node, rosbags' message
classes, plain QoS names) and the code under test is unchanged."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Ros2Binding:
    """``node``: a :class:`stack.ros2.Ros2Node` (``subscribe``, ``publisher``, ``endpoints``,
    ``type_mismatches``, ``close``); ``types``: ROS 2 type name (``sensor_msgs/msg/Imu``) -> message class;
    ``qos``: an object with the ``SENSOR``, ``LATCHED``, ``RELIABLE`` and ``COMMAND`` profiles."""

    node: Any
    types: Mapping[str, type]
    qos: Any


def ros2_binding(dds: Any, name: str) -> Ros2Binding:
    """A binding on a new DDS participant named ``name`` with configuration ``dds`` (a ``DdsConfig``)."""
    from stack.ros2 import Ros2Node, msgs, qos

    return Ros2Binding(Ros2Node(dds, name=name), msgs.MESSAGE_TYPES, qos)
