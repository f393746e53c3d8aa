"""ROS 2's names and times on DDS: topic ``/cmd_vel`` is DDS topic ``rt/cmd_vel``; type
``geometry_msgs/msg/Twist`` is ``geometry_msgs::msg::dds_::Twist_``; a stamp is ``builtin_interfaces/Time``.
"""

from __future__ import annotations

import re

from stack.ros2.msgs import Time

#: ROS 2 prefixes DDS topics of ROS topics with ``rt/``.
TOPIC_PREFIX = "rt/"
_ROS_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def dds_topic(topic: str) -> str:
    """``/cmd_vel`` (or ``cmd_vel``) -> ``rt/cmd_vel``; ValueError naming the topic if it is no ROS name."""
    if not _ROS_NAME.fullmatch(topic):
        raise ValueError(f"topic {topic!r}: not a ROS 2 topic name (e.g. /points or /camera/image_raw)")
    return TOPIC_PREFIX + topic.lstrip("/")


def ros_topic(dds_name: str) -> str:
    """``rt/cmd_vel`` -> ``/cmd_vel``; other DDS topics unchanged."""
    return "/" + dds_name[len(TOPIC_PREFIX) :] if dds_name.startswith(TOPIC_PREFIX) else dds_name


def ros_type(dds_type: str) -> str:
    """``geometry_msgs::msg::dds_::Twist_`` -> ``geometry_msgs/msg/Twist``; other names unchanged."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith("_"):
        return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
    return dds_type


def stamp(t: float) -> Time:
    """Seconds (wall or sim clock) -> ``builtin_interfaces/Time`` (to the nearest nanosecond)."""
    ns = round(t * 1e9)
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def to_seconds(t: Time) -> float:
    """``builtin_interfaces/Time`` -> seconds."""
    return t.sec + t.nanosec * 1e-9
