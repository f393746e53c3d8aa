"""ROS message objects (as deserialised by ``rosbags``) -> project types, keeping the header stamps."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stack.core import CameraFrame, CameraIntrinsics, LidarScan, Pose3D
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement
from stack.replay.camera import camera_model_from_ros
from stack.replay.errors import RecordingError
from stack.replay.image import decode_image
from stack.replay.pointcloud import decode_pointcloud2
from stack.replay.pointcloud import header_stamp as stamp_seconds


def _vec(v: object) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _cov(flat: np.ndarray, n: int) -> np.ndarray | None:
    c = np.asarray(flat, dtype=float).reshape(n, n)
    return None if c[0, 0] < 0 else c  # ROS: -1 in the first element = "not provided"


def imu_from_ros(msg: object) -> ImuMeasurement:
    """sensor_msgs/Imu -> :class:`ImuMeasurement` (orientation None when its covariance starts with -1)."""
    q = msg.orientation
    ori_cov = _cov(msg.orientation_covariance, 3)
    quat = np.array([q.x, q.y, q.z, q.w], dtype=float)
    has_ori = ori_cov is not None and np.linalg.norm(quat) > 0.5
    return ImuMeasurement(
        t=stamp_seconds(msg),
        orientation=quat / np.linalg.norm(quat) if has_ori else None,
        angular_velocity=_vec(msg.angular_velocity)
        if _cov(msg.angular_velocity_covariance, 3) is not None
        else None,
        linear_acceleration=(
            _vec(msg.linear_acceleration) if _cov(msg.linear_acceleration_covariance, 3) is not None else None
        ),
        orientation_cov=ori_cov,
        angular_velocity_cov=_cov(msg.angular_velocity_covariance, 3),
        linear_acceleration_cov=_cov(msg.linear_acceleration_covariance, 3),
        frame=msg.header.frame_id.lstrip("/"),
    )


def pose_from_ros(pose: object) -> Pose3D:
    """geometry_msgs/Pose -> :class:`Pose3D`."""
    q = pose.orientation
    R = (
        Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0)
        else np.eye(3)
    )
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = _vec(pose.position)
    return Pose3D.from_matrix(T)


def odometry_from_ros(msg: object) -> OdometryMeasurement:
    """nav_msgs/Odometry -> :class:`OdometryMeasurement` (pose in ``frame``, twist in ``child_frame``)."""
    tw = msg.twist.twist
    return OdometryMeasurement(
        t=stamp_seconds(msg),
        pose=pose_from_ros(msg.pose.pose),
        twist=np.concatenate([_vec(tw.linear), _vec(tw.angular)]),
        pose_cov=np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6),
        twist_cov=np.asarray(msg.twist.covariance, dtype=float).reshape(6, 6),
        frame=msg.header.frame_id.lstrip("/"),
        child_frame=msg.child_frame_id.lstrip("/"),
    )


def navsat_from_ros(msg: object) -> GnssFix:
    """sensor_msgs/NavSatFix -> :class:`GnssFix` (covariance None when its type is UNKNOWN)."""
    cov = np.asarray(msg.position_covariance, dtype=float).reshape(3, 3)
    return GnssFix(
        t=stamp_seconds(msg),
        latitude=float(msg.latitude),
        longitude=float(msg.longitude),
        altitude=float(msg.altitude),
        cov=cov if int(msg.position_covariance_type) > 0 else None,
        status=int(msg.status.status),
        frame=msg.header.frame_id.lstrip("/"),
    )


def pointcloud2_to_scan(msg: object) -> LidarScan:
    """sensor_msgs/PointCloud2 -> :class:`LidarScan` (x, y, z float32, sensor frame; NaN / zero points
    dropped). Raises :class:`RecordingError` for a cloud without x/y/z."""
    return decode_pointcloud2(msg).scan


def intrinsics_from_camera_info(msg: object) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> :class:`CameraIntrinsics` of the raw image (K; see
    :class:`CameraModel` for the distortion)."""
    return camera_model_from_ros(msg).intrinsics()


def image_to_frame(msg: object, intrinsics: CameraIntrinsics | None = None) -> CameraFrame:
    """A colour / mono sensor_msgs/Image -> :class:`CameraFrame`, (H, W, 3) uint8 RGB; a depth encoding
    raises :class:`RecordingError` (read those with :func:`decode_image`). Without ``intrinsics``: fx = fy =
    the image width, the principal point at the centre (what ``BagReplay`` has always assumed)."""
    if intrinsics is None:
        w, h = int(msg.width), int(msg.height)
        intrinsics = CameraIntrinsics(w, h, float(w), float(w), w / 2.0, h / 2.0)
    out = decode_image(msg, intrinsics=intrinsics)
    if not isinstance(out, CameraFrame):
        reason = f"{msg.encoding!r} is a depth image, not a camera frame"
        raise RecordingError("", out.t, reason, "bad_message")
    return out
