"""The ``replay`` source: read ROS 1 / ROS 2 bags and MCAP files with ``rosbags`` and yield project types."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rosbags.highlevel import AnyReader

from stack.core import CameraFrame, CameraIntrinsics, LidarScan
from stack.localization import EKF, EKFConfig, FilterState, run_filter
from stack.localization.measurements import GnssFix, ImuMeasurement, Measurement, OdometryMeasurement
from stack.replay.convert import (
    image_to_frame,
    imu_from_ros,
    intrinsics_from_camera_info,
    navsat_from_ros,
    odometry_from_ros,
    pointcloud2_to_scan,
)

log = logging.getLogger(__name__)

ReplayItem = ImuMeasurement | OdometryMeasurement | GnssFix | LidarScan | CameraFrame

#: Message types the source converts (ROS 2 names; ROS 1 types are normalised to these by rosbags).
SUPPORTED_TYPES = (
    "sensor_msgs/msg/Imu",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/NavSatFix",
    "sensor_msgs/msg/PointCloud2",
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/CameraInfo",
)


@dataclass(frozen=True)
class ReplayMessage:
    """One converted message: ``arrival`` = the bag's receive time (s), ``item.t`` = its header stamp."""

    arrival: float
    topic: str
    item: ReplayItem


class BagReplay:
    """Iterate a recording (a ROS 1 ``.bag``, a ROS 2 bag folder or an ``.mcap``) in receive order.

    ``topics`` restricts the topics read (default: every supported one). CameraInfo messages are not yielded:
    they set the intrinsics of later Images with the same frame id.
    """

    def __init__(self, path: str | Path, topics: list[str] | None = None) -> None:
        self.path = Path(path)
        self.topics = topics

    def topic_types(self) -> dict[str, str]:
        """Topic -> message type for every connection of the recording."""
        with AnyReader([self.path]) as reader:
            return {c.topic: c.msgtype for c in reader.connections}

    def __iter__(self) -> Iterator[ReplayMessage]:
        intrinsics: dict[str, CameraIntrinsics] = {}
        with AnyReader([self.path]) as reader:
            conns = [
                c
                for c in reader.connections
                if c.msgtype in SUPPORTED_TYPES and (self.topics is None or c.topic in self.topics)
            ]
            if self.topics is not None:
                missing = set(self.topics) - {c.topic for c in conns}
                if missing:
                    log.warning("topics not in %s (or unsupported): %s", self.path.name, sorted(missing))
            for conn, t_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                kind = conn.msgtype.rsplit("/", 1)[-1]
                if kind == "CameraInfo":
                    intrinsics[msg.header.frame_id] = intrinsics_from_camera_info(msg)
                    continue
                item: ReplayItem
                if kind == "Imu":
                    item = imu_from_ros(msg)
                elif kind == "Odometry":
                    item = odometry_from_ros(msg)
                elif kind == "NavSatFix":
                    item = navsat_from_ros(msg)
                elif kind == "PointCloud2":
                    item = pointcloud2_to_scan(msg)
                else:
                    item = image_to_frame(msg, intrinsics.get(msg.header.frame_id))
                yield ReplayMessage(t_ns * 1e-9, conn.topic, item)


@dataclass(frozen=True)
class ReplayRun:
    """Result of :func:`replay_through_ekf`: the 30 Hz (config rate) track, the filter and the raw fixes."""

    track: list[FilterState]
    ekf: EKF
    fixes: list[GnssFix]


def replay_through_ekf(path: str | Path, config: EKFConfig) -> ReplayRun:
    """Replay a recording through a fresh :class:`EKF`: each configured sensor reads its ``topic``; GNSS
    fixes on any NavSatFix topic are also returned (for plots and checks)."""
    topic_to_sensor = {s.topic: name for name, s in config.sensors.items() if s.topic}
    if not topic_to_sensor:
        raise ValueError("no sensor of the EKF config names a topic")
    replay = BagReplay(path)
    types = replay.topic_types()
    fix_topics = {t for t, ty in types.items() if ty == "sensor_msgs/msg/NavSatFix"}
    replay.topics = sorted(set(topic_to_sensor) | fix_topics)
    fixes: list[GnssFix] = []

    def stream() -> Iterator[tuple[float, str, Measurement]]:
        for m in replay:
            if isinstance(m.item, GnssFix):
                fixes.append(m.item)
            if m.topic in topic_to_sensor:
                yield m.arrival, topic_to_sensor[m.topic], m.item

    ekf = EKF(config)
    track = run_filter(stream(), ekf)
    return ReplayRun(track, ekf, fixes)
