"""Write what the stack sees and does into an MCAP file of ROS 2 messages (``ros2msg`` schemas, CDR
payloads), which Foxglove and ``ros2 bag`` open without plugins.

Crash behaviour: messages are gathered in chunks of ``chunk_size`` bytes (zstd-compressed) and each full
chunk is flushed to the file as soon as it is complete. A process that dies before :meth:`Recorder.close`
leaves a file without its summary and footer: index-based readers (rosbags, ``ros2 bag``) refuse it,
streaming readers (Foxglove, ``mcap recover``, :class:`stack.replay.Playback`) read every complete chunk,
so at most the last ``chunk_size`` bytes of messages are lost.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from mcap.writer import CompressionType, Writer

from stack.recording import sensors
from stack.recording.navigation import (
    encode_command,
    encode_costmap,
    encode_goal,
    encode_path,
    encode_stage_status,
)
from stack.recording.schemas import schema_text, serialize
from stack.recording.sensors import Encoded

log = logging.getLogger(__name__)

Encoder = Callable[[Any], list[Encoded]]


@dataclass(frozen=True)
class TopicSpec:
    """How one topic is recorded: ``encode`` turns a project value into ROS messages (the topic's own
    and companions under ``topic + suffix``), header stamps from the value's own time."""

    encode: Encoder
    description: str = ""


def default_topics() -> dict[str, TopicSpec]:
    """The stack's topics and their ROS 2 types (a fresh dict: callers may add or replace entries)."""
    return {
        "/lidar/points": TopicSpec(
            sensors.encode_scan, "LidarScan -> sensor_msgs/PointCloud2 (sensor frame)"
        ),
        "/camera/image": TopicSpec(
            sensors.encode_frame, "CameraFrame -> Image rgb8, /camera_info, /depth 32FC1, /labels mono8"
        ),
        "/camera/depth": TopicSpec(sensors.encode_depth, "DepthImage -> Image 32FC1 metres"),
        "/imu/data": TopicSpec(sensors.encode_imu, "ImuMeasurement -> sensor_msgs/Imu"),
        "/odom": TopicSpec(sensors.encode_odometry, "OdometryMeasurement -> nav_msgs/Odometry"),
        "/ground_truth/odom": TopicSpec(
            sensors.encode_odometry, "RobotState -> nav_msgs/Odometry (the pose used)"
        ),
        "/gps/fix": TopicSpec(sensors.encode_gnss, "GnssFix -> sensor_msgs/NavSatFix"),
        "/tf": TopicSpec(sensors.encode_tf, "RobotState / transforms -> tf2_msgs/TFMessage"),
        "/tf_static": TopicSpec(sensors.encode_tf, "sensor mounts -> tf2_msgs/TFMessage"),
        "/costmap/local": TopicSpec(
            encode_costmap, "Costmap -> OccupancyGrid (Nav2 values) + /raw_costs mono8"
        ),
        "/costmap/global": TopicSpec(
            encode_costmap, "Costmap -> OccupancyGrid (Nav2 values) + /raw_costs mono8"
        ),
        "/plan/global": TopicSpec(encode_path, "GlobalPlan(Snapshot) -> nav_msgs/Path"),
        "/plan/local": TopicSpec(encode_path, "LocalPlanSnapshot band -> nav_msgs/Path"),
        "/cmd_vel": TopicSpec(encode_command, "VelocityCommand -> geometry_msgs/Twist"),
        "/goal_pose": TopicSpec(encode_goal, "GoalStatus / Pose2D -> geometry_msgs/PoseStamped"),
        "/diagnostics": TopicSpec(encode_stage_status, "HealthSnapshot -> diagnostic_msgs/DiagnosticArray"),
    }


class Recorder:
    """Thread-safe MCAP writer: ``write(topic, value, t)`` with ``t`` the log time (s, >= 0).

    ``topics``: topic -> :class:`TopicSpec` (default :func:`default_topics`); writing an unknown topic is a
    ``KeyError`` naming the known ones. Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        topics: Mapping[str, TopicSpec] | None = None,
        *,
        chunk_size: int = 1024 * 1024,
        compression: Literal["zstd", "lz4", "none"] = "zstd",
    ) -> None:
        self.path = Path(path)
        self.topics = dict(default_topics() if topics is None else topics)
        self._lock = threading.Lock()
        self._file = self.path.open("wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(profile="ros2", library="offroad-nav")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.closed = False
        self.counts: dict[str, int] = {}  #: messages written per topic (companions included)

    def _channel(self, topic: str, msgtype: str) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(msgtype)
            if sid is None:
                sid = self._writer.register_schema(msgtype, "ros2msg", schema_text(msgtype).encode())
                self._schemas[msgtype] = sid
            ch = self._channels[topic] = self._writer.register_channel(topic, "cdr", sid)
        return ch

    def write(self, topic: str, value: object, t: float) -> None:
        """Encode ``value`` with the topic's converter; append it and its companions at log time ``t``."""
        spec = self.topics.get(topic)
        if spec is None:
            raise KeyError(f"topic {topic!r} has no converter (known: {sorted(self.topics)})")
        if t < 0:
            raise ValueError(f"log time {t} s of {topic!r} is negative")
        encoded = [
            (topic + suffix, msgtype, serialize(msg, msgtype)) for suffix, msgtype, msg in spec.encode(value)
        ]
        log_ns = round(t * 1e9)
        with self._lock:
            if self.closed:
                raise RuntimeError(f"recorder of {self.path.name} is closed")
            for name, msgtype, data in encoded:
                ch = self._channel(name, msgtype)
                seq = self._sequence.get(name, 0)
                self._writer.add_message(ch, log_time=log_ns, data=data, publish_time=log_ns, sequence=seq)
                self._sequence[name] = seq + 1
                self.counts[name] = self.counts.get(name, 0) + 1
            self._file.flush()  # a chunk the writer just completed reaches the file now, not at close

    def close(self) -> None:
        """Write the last chunk, the index and the footer; idempotent."""
        with self._lock:
            if self.closed:
                return
            self.closed = True
            try:
                self._writer.finish()
                self._file.flush()
            finally:
                self._file.close()
        log.info(
            "recorded %d messages on %d topics into %s",
            sum(self.counts.values()),
            len(self.counts),
            self.path,
        )

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
