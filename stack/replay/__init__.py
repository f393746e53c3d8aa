"""Log replay: ROS 1 / ROS 2 bags and MCAP (via ``rosbags``) -> the stack's types, original stamps.

:class:`Playback` yields every readable topic in stamp order and reports what it skips; :class:`BagReplay`
is the receive-order reader behind ``offroad-nav replay`` (the EKF's topics only).
"""

from stack.replay.camera import CameraModel, Undistorter, camera_model_from_ros
from stack.replay.convert import (
    image_to_frame,
    imu_from_ros,
    intrinsics_from_camera_info,
    navsat_from_ros,
    odometry_from_ros,
    pointcloud2_to_scan,
    pose_from_ros,
    stamp_seconds,
)
from stack.replay.errors import IssueKind, RecordingError, TransformError
from stack.replay.image import decode_compressed_image, decode_image
from stack.replay.playback import (
    Playback,
    PlaybackConfig,
    PlaybackIssue,
    PlaybackItem,
    PlaybackMessage,
    PlaybackReport,
)
from stack.replay.pointcloud import decode_pointcloud2
from stack.replay.reader import (
    SUPPORTED_TYPES,
    BagReplay,
    ReplayItem,
    ReplayMessage,
    ReplayRun,
    replay_through_ekf,
)
from stack.replay.tf import TransformTree, transforms_from_ros
from stack.replay.types import DecodedCloud, DepthImage, StampedTransform, TransformBatch

__all__ = [
    "SUPPORTED_TYPES",
    "BagReplay",
    "CameraModel",
    "DecodedCloud",
    "DepthImage",
    "IssueKind",
    "Playback",
    "PlaybackConfig",
    "PlaybackIssue",
    "PlaybackItem",
    "PlaybackMessage",
    "PlaybackReport",
    "RecordingError",
    "ReplayItem",
    "ReplayMessage",
    "ReplayRun",
    "StampedTransform",
    "TransformBatch",
    "TransformError",
    "TransformTree",
    "Undistorter",
    "camera_model_from_ros",
    "decode_compressed_image",
    "decode_image",
    "decode_pointcloud2",
    "image_to_frame",
    "imu_from_ros",
    "intrinsics_from_camera_info",
    "navsat_from_ros",
    "odometry_from_ros",
    "pointcloud2_to_scan",
    "pose_from_ros",
    "replay_through_ekf",
    "stamp_seconds",
    "transforms_from_ros",
]
