"""ROS message objects (as deserialised by ``rosbags``) -> project types, keeping the header stamps."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stack.core import CameraFrame, CameraIntrinsics, LidarScan, Pose3D
from stack.localization.measurements import GnssFix, ImuMeasurement, OdometryMeasurement

#: PointField datatype codes -> numpy dtypes.
_POINTFIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def stamp_seconds(msg: object) -> float:
    """Header stamp of a message, in seconds."""
    s = msg.header.stamp
    return float(s.sec) + float(s.nanosec) * 1e-9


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
    """sensor_msgs/PointCloud2 -> :class:`LidarScan` (x, y, z float32, sensor frame; NaNs dropped)."""
    fields = {f.name: f for f in msg.fields}
    names = [n for n in ("x", "y", "z") if n in fields]
    if len(names) != 3:
        raise ValueError(f"PointCloud2 without x/y/z fields: {sorted(fields)}")
    endian = ">" if msg.is_bigendian else "<"
    dtype = np.dtype(
        {
            "names": names,
            "formats": [endian + _POINTFIELD_DTYPES[fields[n].datatype] for n in names],
            "offsets": [fields[n].offset for n in names],
            "itemsize": msg.point_step,
        }
    )
    n = msg.width * msg.height
    data = np.frombuffer(np.asarray(msg.data, dtype=np.uint8).tobytes(), dtype=dtype, count=n)
    pts = np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float32)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return LidarScan(t=stamp_seconds(msg), frame=msg.header.frame_id.lstrip("/"), points=pts)


def intrinsics_from_camera_info(msg: object) -> CameraIntrinsics:
    """sensor_msgs/CameraInfo -> :class:`CameraIntrinsics` (K only; distortion is not modelled)."""
    K = np.asarray(msg.k if hasattr(msg, "k") else msg.K, dtype=float).reshape(3, 3)
    return CameraIntrinsics(int(msg.width), int(msg.height), K[0, 0], K[1, 1], K[0, 2], K[1, 2])


def image_to_frame(msg: object, intrinsics: CameraIntrinsics | None = None) -> CameraFrame:
    """sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8, mono8) -> :class:`CameraFrame`, (H, W, 3) uint8 RGB."""
    h, w, enc = int(msg.height), int(msg.width), msg.encoding.lower()
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8uc1": 1, "8uc3": 3}
    if enc not in channels:
        raise ValueError(f"unsupported image encoding {msg.encoding!r}")
    c = channels[enc]
    buf = np.asarray(msg.data, dtype=np.uint8).reshape(h, int(msg.step))[:, : w * c].reshape(h, w, c)
    if c == 1:
        rgb = np.repeat(buf, 3, axis=2)
    elif enc.startswith("bgr"):
        rgb = buf[:, :, 2::-1]
    else:
        rgb = buf[:, :, :3]
    if intrinsics is None:
        intrinsics = CameraIntrinsics(w, h, float(w), float(w), w / 2.0, h / 2.0)
    return CameraFrame(
        t=stamp_seconds(msg),
        frame=msg.header.frame_id.lstrip("/"),
        rgb=np.ascontiguousarray(rgb),
        intrinsics=intrinsics,
    )
