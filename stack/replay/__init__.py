"""Log replay: ROS 1 / ROS 2 bags and MCAP (via ``rosbags``) -> the stack's types, original stamps."""

from stack.replay.convert import (
    image_to_frame,
    imu_from_ros,
    intrinsics_from_camera_info,
    navsat_from_ros,
    odometry_from_ros,
    pointcloud2_to_scan,
    stamp_seconds,
)
from stack.replay.reader import (
    SUPPORTED_TYPES,
    BagReplay,
    ReplayItem,
    ReplayMessage,
    ReplayRun,
    replay_through_ekf,
)

__all__ = [
    "SUPPORTED_TYPES",
    "BagReplay",
    "ReplayItem",
    "ReplayMessage",
    "ReplayRun",
    "image_to_frame",
    "imu_from_ros",
    "intrinsics_from_camera_info",
    "navsat_from_ros",
    "odometry_from_ros",
    "pointcloud2_to_scan",
    "replay_through_ekf",
    "stamp_seconds",
]
