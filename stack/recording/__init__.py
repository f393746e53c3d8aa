"""Recording: the stack's inputs and outputs as ROS 2 messages in an MCAP file (Foxglove, ``ros2 bag``)."""

from stack.recording.navigation import (
    DIAGNOSTIC_LEVELS,
    NAV2_OCCUPANCY,
    RAW_COSTS_SUFFIX,
    encode_command,
    encode_costmap,
    encode_goal,
    encode_path,
    encode_stage_status,
    nav2_occupancy_table,
)
from stack.recording.recorder import Recorder, TopicSpec, default_topics
from stack.recording.schemas import schema_text
from stack.recording.sensors import (
    Encoded,
    encode_depth,
    encode_frame,
    encode_gnss,
    encode_imu,
    encode_odometry,
    encode_scan,
    encode_tf,
    state_transform,
)

__all__ = [
    "DIAGNOSTIC_LEVELS",
    "NAV2_OCCUPANCY",
    "RAW_COSTS_SUFFIX",
    "Encoded",
    "Recorder",
    "TopicSpec",
    "default_topics",
    "encode_command",
    "encode_costmap",
    "encode_depth",
    "encode_frame",
    "encode_goal",
    "encode_gnss",
    "encode_imu",
    "encode_odometry",
    "encode_path",
    "encode_scan",
    "encode_stage_status",
    "encode_tf",
    "nav2_occupancy_table",
    "schema_text",
    "state_transform",
]
