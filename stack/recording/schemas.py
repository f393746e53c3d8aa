"""ROS 2 message classes, ``ros2msg`` schema texts and CDR serialisation, from rosbags' typestore of the
ROS 2 Humble interfaces (the definitions Foxglove and ``ros2 bag`` expect)."""

from __future__ import annotations

from functools import cache

import numpy as np
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T = TYPESTORE.types


@cache
def schema_text(msgtype: str) -> str:
    """The ``ros2msg`` schema of ``msgtype`` with its dependencies (``MSG:`` sections), as ``ros2 bag``
    writes it into an MCAP file."""
    text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return text


def serialize(msg: object, msgtype: str) -> bytes:
    """CDR (little-endian) payload of a message object."""
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype))


def time_msg(t: float) -> object:
    """builtin_interfaces/Time of ``t`` seconds (rounded to the nanosecond; t >= 0)."""
    ns = round(t * 1e9)
    if ns < 0:
        raise ValueError(f"stamp {t} s is negative")
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame: str) -> object:
    return T["std_msgs/msg/Header"](stamp=time_msg(t), frame_id=frame)


def vector3(v: np.ndarray | tuple[float, float, float]) -> object:
    return T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def point(v: np.ndarray | tuple[float, float, float]) -> object:
    return T["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quaternion(q: np.ndarray | tuple[float, float, float, float]) -> object:
    """geometry_msgs/Quaternion of (x, y, z, w)."""
    return T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def yaw_quaternion(yaw: float) -> object:
    return quaternion((0.0, 0.0, float(np.sin(yaw / 2.0)), float(np.cos(yaw / 2.0))))
