"""ROS 2 over DDS without a ROS installation: message types (:mod:`stack.ros2.msgs`), the fast CDR path,
QoS profiles, the Cyclone configuration and a small participant (:class:`Ros2Node`).

The names below load on first use, so reading a robot file (which holds a :class:`DdsConfig`) does not
load the DDS library.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

_EXPORTS = {
    "DdsConfig": "config",
    "cyclone_xml": "config",
    "loopback_config": "config",
    "Qos": "qos",
    "SENSOR": "qos",
    "COMMAND": "qos",
    "LATCHED": "qos",
    "RELIABLE": "qos",
    "Ros2Node": "node",
    "Publisher": "node",
    "Subscription": "node",
    "Endpoint": "discovery",
    "TypeMismatch": "discovery",
    "stamp": "names",
    "to_seconds": "names",
    "dds_topic": "names",
}
__all__ = [
    "COMMAND",
    "DdsConfig",
    "Endpoint",
    "LATCHED",
    "Publisher",
    "Qos",
    "RELIABLE",
    "Ros2Node",
    "SENSOR",
    "Subscription",
    "TypeMismatch",
    "cyclone_xml",
    "dds_topic",
    "loopback_config",
    "stamp",
    "to_seconds",
]

if TYPE_CHECKING:
    from stack.ros2.config import DdsConfig, cyclone_xml, loopback_config
    from stack.ros2.discovery import Endpoint, TypeMismatch
    from stack.ros2.names import dds_topic, stamp, to_seconds
    from stack.ros2.node import Publisher, Ros2Node, Subscription
    from stack.ros2.qos import COMMAND, LATCHED, RELIABLE, SENSOR, Qos


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'stack.ros2' has no attribute {name!r}")
    return getattr(importlib.import_module(f"stack.ros2.{_EXPORTS[name]}"), name)
